//! The processes of one `talus run`: a single process, or the ranks of an MPI job
//! (`mpirun -n K talus run CONFIG`, built with the cargo feature `mpi`) that share a sweep's
//! cases between them.
//!
//! The protocol is deliberately small. Rank 0 alone touches what the ranks share (the output
//! lock, the stored config, the aggregate) and tells every rank whether it succeeded
//! ([`Ranks::after_root`]); rank r then runs the cases k with k mod K = r, each in its own
//! `run_K/` directory, exactly as one process would run them (a case is deterministic for any
//! thread count, so its result does not depend on where it ran); finally every rank sends its
//! results to rank 0 ([`Ranks::gather_at_root`]), which writes `summary.json` and the plots.
//! A case that fails comes back as its error and is reported by rank 0; a rank that dies
//! takes the job down through `mpirun`, which reports it: nothing is hidden.
//!
//! Without the `mpi` feature a process started by an MPI launcher with more than one rank
//! refuses to run: K copies would each run every case into the same directory.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// The environment variables through which MPI launchers (Open MPI's `mpirun`, MPICH's and
/// Slurm's PMI) tell a process the size of its job.
const LAUNCHER_SIZE_VARIABLES: [&str; 2] = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"];

/// The number of ranks an MPI launcher started this process among, if one did.
pub fn launcher_size() -> Option<usize> {
    LAUNCHER_SIZE_VARIABLES
        .iter()
        .find_map(|v| std::env::var(v).ok()?.trim().parse().ok())
}

/// This process's place among the processes of a run.
pub struct Ranks {
    #[cfg(feature = "mpi")]
    mpi: Option<mpi_world::World>,
}

impl Ranks {
    /// One process on its own, whatever launched it.
    pub fn single() -> Self {
        Self {
            #[cfg(feature = "mpi")]
            mpi: None,
        }
    }

    /// Join the job that started this process: MPI's world when an MPI launcher started it
    /// (feature `mpi`), else a single process. `command` names the command for the error
    /// when the launcher started several ranks and this binary cannot share work between
    /// them.
    pub fn join(command: &str) -> Result<Self, String> {
        let launched = launcher_size();
        #[cfg(feature = "mpi")]
        if launched.is_some() {
            return Ok(Self {
                mpi: Some(mpi_world::World::initialize()?),
            });
        }
        match launched {
            Some(k) if k > 1 => Err(format!(
                "`{command}` was started as {k} MPI ranks, but this binary was built without the \
                 `mpi` feature: every rank would run every case into the same directory. Build \
                 it with `cargo build --release --features mpi`, or run one process"
            )),
            _ => Ok(Self::single()),
        }
    }

    /// Refuse to run as several ranks: for commands that do not share work between ranks.
    pub fn refuse_many(command: &str) -> Result<(), String> {
        match launcher_size() {
            Some(k) if k > 1 => Err(format!(
                "`{command}` runs in one process, but it was started as {k} MPI ranks: each \
                 would write the same directory. Run it without mpirun"
            )),
            _ => Ok(()),
        }
    }

    /// This process's rank, 0 ≤ rank < size.
    pub fn rank(&self) -> usize {
        #[cfg(feature = "mpi")]
        if let Some(w) = &self.mpi {
            return w.rank();
        }
        0
    }

    /// The number of ranks.
    pub fn size(&self) -> usize {
        #[cfg(feature = "mpi")]
        if let Some(w) = &self.mpi {
            return w.size();
        }
        1
    }

    /// Whether this is rank 0, the one that writes what the ranks share.
    pub fn is_root(&self) -> bool {
        self.rank() == 0
    }

    /// The cores this rank may use: the cores it can run on, divided among the ranks on its
    /// node that can run on them too (an unbound `mpirun -n 2` on two cores gives each rank
    /// one; ranks bound to a core each see one already).
    pub fn cores(&self) -> usize {
        let own = crate::jobs::available_cores();
        #[cfg(feature = "mpi")]
        if let Some(w) = &self.mpi {
            return w.cores(own);
        }
        own
    }

    /// The cases this rank runs out of `n`: see [`deal`].
    pub fn share(&self, n: usize) -> Vec<usize> {
        deal(self.rank(), self.size(), n)
    }

    /// Make rank 0's outcome of a step only it takes (`outcome`; other ranks pass `Ok(())`)
    /// every rank's: each returns `Err` with rank 0's message when rank 0 failed.
    pub fn after_root(&self, outcome: Result<(), String>) -> Result<(), String> {
        #[cfg(feature = "mpi")]
        if let Some(w) = &self.mpi {
            let message = outcome.err().unwrap_or_default().into_bytes();
            let shared = w.broadcast_from_root(message);
            return if shared.is_empty() {
                Ok(())
            } else {
                Err(String::from_utf8_lossy(&shared).into_owned())
            };
        }
        outcome
    }

    /// Gather every rank's results at rank 0. `mine` are the cases this rank ran (from
    /// [`Ranks::share`]) and `local` their results in that order. Rank 0 gets all `n` in case
    /// order; the other ranks get `None`. A case no rank sent back is an error naming it.
    pub fn gather_at_root<T: Serialize + DeserializeOwned>(
        &self,
        n: usize,
        mine: &[usize],
        local: Vec<T>,
    ) -> Result<Option<Vec<T>>, String> {
        let pairs: Vec<(usize, T)> = mine.iter().copied().zip(local).collect();
        let parts = {
            #[cfg(feature = "mpi")]
            match &self.mpi {
                Some(w) => {
                    // every rank must take part in the gather: a rank that cannot encode its
                    // results sends the reason, which rank 0 then fails to decode and reports
                    let bytes = serde_json::to_vec(&pairs).unwrap_or_else(|e| {
                        format!("rank {} could not encode its results: {e}", w.rank()).into_bytes()
                    });
                    match w.gather_at_root(bytes) {
                        Some(all) => all
                            .iter()
                            .enumerate()
                            .map(|(rank, b)| decode(rank, b))
                            .collect::<Result<Vec<_>, _>>()?,
                        None => return Ok(None),
                    }
                }
                None => vec![pairs],
            }
            #[cfg(not(feature = "mpi"))]
            vec![pairs]
        };
        in_case_order(n, parts).map(Some)
    }
}

/// One rank's (case, result) list as it sent it; an error quoting what it sent otherwise.
#[cfg_attr(not(feature = "mpi"), allow(dead_code))]
fn decode<T: DeserializeOwned>(rank: usize, bytes: &[u8]) -> Result<Vec<(usize, T)>, String> {
    serde_json::from_slice(bytes).map_err(|e| {
        let sent = String::from_utf8_lossy(&bytes[..bytes.len().min(300)]).into_owned();
        format!("the results of rank {rank} did not decode ({e}): {sent}")
    })
}

/// The cases rank `rank` of `size` runs out of `n`: k with k mod size = rank, in increasing
/// order (round robin, so that a sweep's neighbouring cases, often of similar cost, land on
/// different ranks).
pub fn deal(rank: usize, size: usize, n: usize) -> Vec<usize> {
    (rank..n).step_by(size.max(1)).collect()
}

/// The results of every rank (`parts`, each a list of (case, result)) laid out by case.
fn in_case_order<T>(n: usize, parts: Vec<Vec<(usize, T)>>) -> Result<Vec<T>, String> {
    let mut slots: Vec<Option<T>> = (0..n).map(|_| None).collect();
    for (k, r) in parts.into_iter().flatten() {
        let slot = slots
            .get_mut(k)
            .ok_or_else(|| format!("a rank sent back case {k}, but there are only {n}"))?;
        *slot = Some(r);
    }
    slots
        .into_iter()
        .enumerate()
        .map(|(k, r)| r.ok_or_else(|| format!("no rank sent back a result for case {k}")))
        .collect()
}

#[cfg(feature = "mpi")]
mod mpi_world {
    //! The MPI calls, all from the main thread (`MPI_THREAD_FUNNELED`).
    use mpi::datatype::PartitionMut;
    use mpi::environment::Universe;
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;

    /// MPI's world communicator, and how many of its ranks share this node.
    pub struct World {
        world: SimpleCommunicator,
        on_node: usize,
        // dropped last: finalises MPI
        _universe: Universe,
    }

    impl World {
        /// `MPI_Init_thread` (funneled: the cases' threads make no MPI calls).
        pub fn initialize() -> Result<Self, String> {
            let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Funneled)
                .ok_or("MPI was already initialised in this process")?;
            let world = universe.world();
            let on_node = world.split_shared(world.rank()).size().max(1) as usize;
            Ok(Self {
                world,
                on_node,
                _universe: universe,
            })
        }

        pub fn rank(&self) -> usize {
            self.world.rank() as usize
        }

        pub fn size(&self) -> usize {
            self.world.size() as usize
        }

        /// `own` cores this process can run on, shared with the other ranks of its node
        /// unless the launcher bound it to fewer cores than the node has.
        pub fn cores(&self, own: usize) -> usize {
            let node = node_cores().unwrap_or(own);
            if own < node {
                own
            } else {
                (own / self.on_node).max(1)
            }
        }

        /// Rank 0's bytes, at every rank (rank 0's `bytes` is sent, the others' ignored).
        pub fn broadcast_from_root(&self, bytes: Vec<u8>) -> Vec<u8> {
            let root = self.world.process_at_rank(0);
            let mut len = bytes.len() as u64;
            root.broadcast_into(&mut len);
            let mut buf = if self.rank() == 0 {
                bytes
            } else {
                vec![0u8; len as usize]
            };
            if len > 0 {
                root.broadcast_into(&mut buf[..]);
            }
            buf
        }

        /// Every rank's bytes, at rank 0 in rank order; `None` elsewhere.
        pub fn gather_at_root(&self, bytes: Vec<u8>) -> Option<Vec<Vec<u8>>> {
            let root = self.world.process_at_rank(0);
            let len = bytes.len() as i32;
            if self.rank() != 0 {
                root.gather_into(&len);
                root.gather_varcount_into(&bytes[..]);
                return None;
            }
            let mut counts = vec![0i32; self.size()];
            root.gather_into_root(&len, &mut counts[..]);
            let offsets: Vec<i32> = counts
                .iter()
                .scan(0, |at, &c| {
                    let here = *at;
                    *at += c;
                    Some(here)
                })
                .collect();
            let mut all = vec![0u8; counts.iter().map(|&c| c as usize).sum()];
            {
                let mut parts = PartitionMut::new(&mut all[..], &counts[..], &offsets[..]);
                root.gather_varcount_into_root(&bytes[..], &mut parts);
            }
            let mut at = 0;
            Some(
                counts
                    .iter()
                    .map(|&c| {
                        let part = all[at..at + c as usize].to_vec();
                        at += c as usize;
                        part
                    })
                    .collect(),
            )
        }
    }

    /// The node's online cores (`/sys/devices/system/cpu/online`, e.g. "0-15"), if readable.
    fn node_cores() -> Option<usize> {
        let text = std::fs::read_to_string("/sys/devices/system/cpu/online").ok()?;
        text.trim()
            .split(',')
            .map(|range| match range.split_once('-') {
                Some((a, b)) => Some(b.parse::<usize>().ok()? + 1 - a.parse::<usize>().ok()?),
                None => range.parse::<usize>().ok().map(|_| 1),
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_dealt_round_robin_and_laid_back_in_order() {
        assert_eq!(deal(1, 3, 8), vec![1, 4, 7]);
        assert_eq!(deal(2, 3, 2), Vec::<usize>::new());
        let parts: Vec<Vec<(usize, usize)>> = (0..3)
            .map(|r| deal(r, 3, 8).into_iter().map(|k| (k, 10 * k)).collect())
            .collect();
        let mut dealt: Vec<usize> = parts.iter().flatten().map(|&(k, _)| k).collect();
        dealt.sort();
        assert_eq!(dealt, (0..8).collect::<Vec<_>>(), "each case exactly once");
        let all = in_case_order(8, parts).unwrap();
        assert_eq!(all, (0..8).map(|k| 10 * k).collect::<Vec<_>>());
    }

    #[test]
    fn a_missing_or_stray_case_is_an_error() {
        let e = in_case_order(3, vec![vec![(0, 'a'), (2, 'c')]]).unwrap_err();
        assert!(e.contains("case 1"), "{e}");
        let e = in_case_order(2, vec![vec![(0, 'a'), (1, 'b'), (5, 'x')]]).unwrap_err();
        assert!(e.contains("case 5"), "{e}");
    }

    #[test]
    fn a_rank_that_sent_an_error_is_named_with_it() {
        let sent = b"rank 1 could not encode its results: boom";
        let e = decode::<u8>(1, sent).unwrap_err();
        assert!(e.contains("rank 1") && e.contains("boom"), "{e}");
        assert_eq!(decode::<u8>(0, b"[[2,7]]").unwrap(), vec![(2, 7)]);
    }

    #[test]
    fn a_single_process_runs_every_case() {
        let r = Ranks::single();
        assert_eq!((r.rank(), r.size()), (0, 1));
        assert_eq!(r.share(4), vec![0, 1, 2, 3]);
        let back = r.gather_at_root(4, &[0, 1, 2, 3], vec!['a', 'b', 'c', 'd']);
        assert_eq!(back.unwrap(), Some(vec!['a', 'b', 'c', 'd']));
        assert_eq!(r.after_root(Err("x".into())), Err("x".into()));
    }
}
