//! `talus probe collision`: a two-sphere impact through the real engine; `talus probe pull`:
//! a quasi-static loading and unloading cycle at imposed separation.

use serde_json::json;
use std::path::Path;
use talus_core::config::read_toml_file;
use talus_core::dem::config::build_contact_law;
use talus_core::dem::probe::{CollisionSetup, collide, reference_head_on};
use talus_core::error::ConfigError;
use talus_core::registry::ParamKind;

fn check(option: &str, x: f64, kind: ParamKind) -> Result<f64, ConfigError> {
    if kind.admits(x) {
        Ok(x)
    } else {
        Err(ConfigError::new(
            option,
            format!("got {x}; expected {kind}"),
        ))
    }
}

/// Refuse to write `--series` over an existing file (as `--vtu` and `--maps` refuse): a
/// probe's output never replaces one the user already has.
fn refuse_existing(series: Option<&Path>) -> Result<(), ConfigError> {
    match series {
        Some(p) if p.exists() => Err(ConfigError::new(
            "--series",
            format!("{} exists; remove it or name another file", p.display()),
        )),
        _ => Ok(()),
    }
}

/// Most separation increments per leg of `probe pull` (each is one force evaluation; a
/// million resolve any law's curve far below plotting resolution).
pub const MAX_PULL_STEPS: usize = 1_000_000;

/// Load the `[contact]` table of a file into a contact law (errors name the file and key).
pub fn load_law(path: &Path) -> Result<talus_core::dem::contact::ContactLaw, ConfigError> {
    let t = read_toml_file(path)?;
    talus_core::config::reject_unknown_keys(&t, "", &["contact"]).map_err(|e| e.in_file(path))?;
    let slots = t.get("contact").and_then(|v| v.as_table()).ok_or_else(|| {
        ConfigError::new(
            "contact",
            "missing; a [contact] table with [contact.normal] etc. is needed",
        )
        .in_file(path)
    })?;
    build_contact_law(slots, "contact").map_err(|e| e.in_file(path))
}

/// The probe's optional extras.
#[derive(Debug, Clone, Default)]
pub struct ProbeOptions {
    /// Initial spin of the first sphere about z (the second gets −spin): relative rolling.
    pub spin: f64,
    /// Where to write the time series (CSV), if anywhere.
    pub series: Option<std::path::PathBuf>,
}

/// Run the probe and format the result.
#[allow(clippy::too_many_arguments)]
pub fn run_collision(
    contact: &Path,
    radius: f64,
    density: f64,
    velocity: f64,
    angle: f64,
    dt: Option<f64>,
    options: &ProbeOptions,
    as_json: bool,
) -> Result<String, ConfigError> {
    let setup = CollisionSetup {
        radius: check("--radius", radius, ParamKind::positive())?,
        density: check("--density", density, ParamKind::positive())?,
        speed: check("--velocity", velocity, ParamKind::positive())?,
        angle_deg: check("--angle", angle, ParamKind::closed_open(0.0, 90.0))?,
        dt: dt
            .map(|d| check("--dt", d, ParamKind::positive()))
            .transpose()?,
        spin: options.spin,
        record: options.series.is_some(),
    };
    refuse_existing(options.series.as_deref())?;
    let law = load_law(contact)?;
    let m_eff = 0.5 * density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let reference = (angle == 0.0).then(|| reference_head_on(&law, m_eff, 0.5 * radius, velocity));
    // the step is the user's only where --dt gave it; otherwise the law sets it
    let r = collide(law, &setup).map_err(|e| match dt {
        Some(_) => ConfigError::new("--dt", e.to_string()),
        None => ConfigError::new("contact", e.to_string()).in_file(contact),
    })?;
    if let Some(path) = &options.series {
        write_series(path, &r.series)?;
    }
    let rel = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) if b != 0.0 => json!((a - b) / b),
        _ => serde_json::Value::Null,
    };
    let mut v = json!({
        "restitution": r.restitution,
        "contact_time": r.contact_time,
        "max_overlap": r.max_overlap,
        "separated": r.separated,
        "dt": r.dt,
        "steps": r.steps,
        "spins_after": r.spins_after,
    });
    if let (Some(t), Some(w)) = (r.tangential_restitution, r.spin_after) {
        v["tangential"] = json!({"restitution": t, "spin_after": w});
    }
    if let Some(f) = reference {
        v["reference"] = serde_json::to_value(f).expect("serialise");
        v["relative_error"] = json!({
            "restitution": rel(Some(r.restitution), Some(f.restitution)),
            "contact_time": rel(r.contact_time, f.contact_time),
            "max_overlap": rel(Some(r.max_overlap), Some(f.max_overlap)),
        });
    }
    if as_json {
        return Ok(serde_json::to_string_pretty(&v).expect("json"));
    }
    let mut s = format!(
        "restitution {:.6}\ncontact time {}\nmax overlap {:.6e}\ntime step {:.3e} ({} steps)\n",
        r.restitution,
        r.contact_time
            .map(|t| format!("{t:.6e}"))
            .unwrap_or("- (the spheres stuck)".into()),
        r.max_overlap,
        r.dt,
        r.steps
    );
    if let Some(t) = r.tangential_restitution {
        s += &format!(
            "tangential restitution {t:.6}, spin after {:.6e}\n",
            r.spin_after.unwrap_or(0.0)
        );
    }
    if let Some(f) = reference {
        s += &format!(
            "exact integration: restitution {:.6}, contact time {}, max overlap {:.6e}\n",
            f.restitution,
            f.contact_time
                .map(|t| format!("{t:.6e}"))
                .unwrap_or("-".into()),
            f.max_overlap
        );
    }
    Ok(s)
}

/// The time series as CSV: time, overlap, closing speed, the two spins about z.
fn write_series(
    path: &Path,
    rows: &[talus_core::dem::probe::SeriesRow],
) -> Result<(), ConfigError> {
    let mut text = String::from("time,overlap,closing_speed,spin_1,spin_2\n");
    for r in rows {
        text += &format!(
            "{:e},{:e},{:e},{:e},{:e}\n",
            r.time, r.overlap, r.closing_speed, r.spin[0], r.spin[1]
        );
    }
    talus_core::io::write_atomic(path, text.as_bytes())
        .map_err(|e| ConfigError::new("--series", e.to_string()))
}

/// Run the pull probe and format the result.
pub fn run_pull(
    contact: &Path,
    setup: &talus_core::dem::pull::PullSetup,
    series: Option<&Path>,
    as_json: bool,
) -> Result<String, ConfigError> {
    check("--radius", setup.radius, ParamKind::positive())?;
    check("--density", setup.density, ParamKind::positive())?;
    check("--depth", setup.depth, ParamKind::open(0.0, setup.radius))?;
    if !(10..=MAX_PULL_STEPS).contains(&setup.steps) {
        return Err(ConfigError::new(
            "--steps",
            format!("got {}; expected 10 to {MAX_PULL_STEPS}", setup.steps),
        ));
    }
    // the separation is imposed through positions of magnitude `radius`: an increment below
    // a thousand of their rounding steps is not resolved
    let increment = 1.25 * setup.depth / setup.steps as f64;
    let resolution = setup.radius * f64::EPSILON;
    if increment < 1.0e3 * resolution {
        return Err(ConfigError::new(
            "--depth",
            format!(
                "{} in {} increments is {increment:.3e} per increment, below what positions of \
                 grains of radius {} resolve (1000 rounding steps, {:.3e}); press deeper or take \
                 fewer --steps",
                setup.depth,
                setup.steps,
                setup.radius,
                1.0e3 * resolution
            ),
        ));
    }
    refuse_existing(series)?;
    let law = load_law(contact)?;
    let reach = law.reach(0.5 * setup.radius);
    if reach.is_nan() || reach >= setup.radius {
        return Err(ConfigError::new(
            "contact",
            format!(
                "the law keeps a contact alive to a gap of {reach:.3e}, beyond the grains' own \
                 radius {}: its parameters (e.g. a work of adhesion) are outside the range of \
                 contact mechanics for these grains",
                setup.radius
            ),
        )
        .in_file(contact));
    }
    let r = talus_core::dem::pull::pull(law, setup)
        .map_err(|e| ConfigError::new("--depth", e.to_string()))?;
    if let Some(path) = series {
        let mut text = String::from("overlap,normal_force,active,loading\n");
        for row in &r.series {
            text += &format!(
                "{:e},{:e},{},{}\n",
                row.overlap, row.normal_force, row.active as u8, row.loading as u8
            );
        }
        talus_core::io::write_atomic(path, text.as_bytes())
            .map_err(|e| ConfigError::new("--series", e.to_string()))?;
    }
    if as_json {
        let mut v = serde_json::to_value(&r).expect("serialise");
        v.as_object_mut().expect("object").remove("series");
        return Ok(serde_json::to_string_pretty(&v).expect("json"));
    }
    Ok(format!(
        "largest pull {:.6e}\nforce when the contact forms {:.6e}\nbreaks at overlap {}\nforce \
         at break {:.6e}\nenergy dissipated by the cycle {:.6e}\n",
        r.max_attraction,
        r.force_at_formation,
        r.break_overlap
            .map(|x| format!("{x:.6e}"))
            .unwrap_or("- (it never broke)".into()),
        r.force_at_break,
        r.dissipated
    ))
}
