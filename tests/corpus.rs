//! The bad-input corpus (`tests/corpus/experiment.toml`): every case must be refused by the
//! validation `talus check` and `talus run` share, with its key and message, and without a
//! panic; and random mutations of a valid config (types, signs, NaN, deletions) must each give
//! either a clear error or a config that the same validation accepts, never a panic.

use serde::Deserialize;
use std::path::Path;
use talus::core::error::ConfigError;
use talus::core::experiment::config::ExperimentConfig;
use talus::core::experiment::preflight::preflight;

#[derive(Deserialize)]
struct Corpus {
    case: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    sets: Vec<String>,
    error: Vec<String>,
}

const BASE: &str = "examples/paper/quick.toml";

/// What `talus check` does: load (with overrides), then the preflight.
fn validate(path: &Path, sets: &[String]) -> Result<(), ConfigError> {
    let cfg = ExperimentConfig::load(path, sets)?;
    preflight(&cfg).map(|_| ())
}

#[test]
fn every_corpus_input_is_refused_with_its_key_and_reason() {
    let text = std::fs::read_to_string("tests/corpus/experiment.toml").unwrap();
    let corpus: Corpus = toml::from_str(&text).unwrap();
    assert!(corpus.case.len() >= 150, "{} cases", corpus.case.len());
    let mut wrong = Vec::new();
    for c in &corpus.case {
        let got = std::panic::catch_unwind(|| validate(Path::new(BASE), &c.sets));
        match got {
            Err(_) => wrong.push(format!("{:?}: panicked", c.sets)),
            Ok(Ok(())) => wrong.push(format!("{:?}: accepted", c.sets)),
            Ok(Err(e)) => {
                let msg = e.to_string();
                if let Some(missing) = c.error.iter().find(|s| !msg.contains(s.as_str())) {
                    wrong.push(format!("{:?}: `{msg}` lacks `{missing}`", c.sets));
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {}:\n{}",
        wrong.len(),
        corpus.case.len(),
        wrong.join("\n")
    );
}

/// A small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[(self.next() % items.len() as u64) as usize]
    }
}

/// Every dotted key of a table that holds a scalar or an array.
fn leaves(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) => leaves(inner, &key, out),
            _ => out.push(key),
        }
    }
}

fn remove(t: &mut toml::Table, key: &str) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = t;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .get_mut(*p)
            .and_then(|v| v.as_table_mut())
            .expect("a table on the path");
    }
    cur.remove(parts[parts.len() - 1]);
}

#[test]
fn random_mutations_give_an_error_or_a_valid_config_never_a_panic() {
    let dir = std::env::temp_dir().join(format!("talus-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base: toml::Table = std::fs::read_to_string(BASE).unwrap().parse().unwrap();
    let mut keys = Vec::new();
    leaves(&base, "", &mut keys);
    let values = [
        "nan", "-inf", "inf", "-1", "0", "1e308", "-1e-300", "\"text\"", "true", "[]", "[1, 2]",
        "{}", "2.5", "1000000", "\"auto\"",
    ];
    let mut rng = Rng(20261216);
    let (mut refused, mut accepted) = (0, 0);
    for round in 0..300 {
        let key = rng.pick(&keys).clone();
        let path = dir.join("mutant.toml");
        let mut t = base.clone();
        let sets = if rng.next().is_multiple_of(5) {
            remove(&mut t, &key);
            Vec::new()
        } else {
            vec![format!("{key}={}", rng.pick(&values))]
        };
        std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
        let got = std::panic::catch_unwind(|| validate(&path, &sets));
        match got {
            Err(_) => panic!("round {round}: {key} {sets:?} panicked"),
            Ok(Err(e)) => {
                assert!(!e.message.is_empty(), "round {round}: an empty message");
                refused += 1;
            }
            Ok(Ok(())) => accepted += 1,
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    // most mutations are bad input; some (a seed, a name) are legitimate
    assert!(
        refused > 200 && accepted > 0,
        "refused {refused}, accepted {accepted}"
    );
}

/// The validation is not stricter than the physics: legitimate variants of the quick preset
/// pass it (a uniform field in place of self-gravity, slot tables in place of the shorthand,
/// a layered body, another criterion list, long checkpoints, a seed of 2^63).
#[test]
fn legitimate_variants_are_accepted() {
    let variants: &[&[&str]] = &[
        &["gravity={model=\"uniform\",acceleration=[0,0,-1]}"],
        &["gravity={model=\"direct\",refresh_every=1}"],
        &["criteria=[{model=\"drucker-prager\",fit=\"inscribed\"},{model=\"mohr-coulomb\"}]"],
        &[
            "layout={model=\"layers\",radii=[0.4,0.7],materials=[{cohesion=0.5},{cohesion=0.3},{cohesion=0.1}],names=[\"core\",\"mantle\",\"shell\"]}",
            "sweep={}",
        ],
        &[
            "sweep.core_radius=[]",
            "case=[{layout={model=\"homogeneous\",body={cohesion=0.2}}}]",
        ],
        &[
            "output.checkpoint_seconds=1e9",
            "aggregate.seed=9223372036854775807",
        ],
        &["time.steps_per_contact=5"],
        &["name=\"quick-2.b_c\""],
    ];
    for sets in variants {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        if let Err(e) = validate(Path::new(BASE), &sets) {
            panic!("{sets:?} refused: {e}");
        }
    }
}
