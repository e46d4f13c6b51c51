//! The halo of a spatial domain decomposition, measured on a real packing: what MPI ranks that
//! each own one box of grains would have to exchange every step (`docs/scaling.md`).
//!
//! The boxes come from recursive coordinate bisection (RCB: cut the longest side at the grain
//! quantile that gives each side its share of the ranks), as LAMMPS's `balance rcb` and
//! Zoltan do. A rank's ghosts are the grains, and the periodic images of grains, that are not
//! its own but lie within the ghost cutoff of its box (LAMMPS's definition, so its `Nghost`
//! is directly comparable): every step their positions, velocities and spins come in (the
//! forward exchange), and their forces and torques go back to their owners (the reverse one,
//! when each pair is computed once).

use nalgebra::Vector3;

/// Bytes of a ghost's forward exchange: position, velocity and angular velocity (9 × f64).
pub const FORWARD_BYTES: usize = 72;
/// Bytes of a ghost's reverse exchange: force and torque (6 × f64).
pub const REVERSE_BYTES: usize = 48;

/// One rank's box: [lo, hi] per axis, m.
pub type DomainBox = [[f64; 2]; 3];

/// A decomposition's halo, summed over its ranks.
#[derive(Debug, Clone, PartialEq)]
pub struct Halo {
    /// Ranks.
    pub ranks: usize,
    /// Grains owned by the fullest rank.
    pub max_owned: usize,
    /// Ghost copies over all ranks (periodic self-images included, as LAMMPS counts them).
    pub ghosts: usize,
    /// Ghost copies that come from another rank (the ones that cost a message).
    pub remote_ghosts: usize,
    /// (receiver, sender) rank pairs that exchange at least one ghost: messages per exchange.
    pub messages: usize,
}

impl Halo {
    /// Ghost copies per grain owned, over all ranks.
    pub fn ghost_fraction(&self, grains: usize) -> f64 {
        self.ghosts as f64 / grains as f64
    }

    /// Bytes sent between ranks per step: remote ghosts × (forward + reverse).
    pub fn bytes_per_step(&self) -> usize {
        self.remote_ghosts * (FORWARD_BYTES + REVERSE_BYTES)
    }
}

/// Owner rank of every grain and each rank's box, by recursive coordinate bisection of
/// `positions` inside `bounds` into `ranks` parts (any count, not only powers of two).
pub fn bisect(
    positions: &[Vector3<f64>],
    bounds: DomainBox,
    ranks: usize,
) -> (Vec<usize>, Vec<DomainBox>) {
    let mut owner = vec![0; positions.len()];
    let mut boxes = Vec::with_capacity(ranks);
    let mut all: Vec<usize> = (0..positions.len()).collect();
    split(
        positions,
        &mut all,
        bounds,
        ranks.max(1),
        &mut owner,
        &mut boxes,
    );
    (owner, boxes)
}

fn split(
    positions: &[Vector3<f64>],
    grains: &mut [usize],
    bounds: DomainBox,
    ranks: usize,
    owner: &mut [usize],
    boxes: &mut Vec<DomainBox>,
) {
    if ranks == 1 {
        grains.iter().for_each(|&i| owner[i] = boxes.len());
        boxes.push(bounds);
        return;
    }
    let axis = (0..3)
        .max_by(|&a, &b| {
            let side = |k: usize| bounds[k][1] - bounds[k][0];
            side(a).total_cmp(&side(b))
        })
        .expect("three axes");
    let left_ranks = ranks / 2;
    let cut = grains.len() * left_ranks / ranks;
    grains.sort_unstable_by(|&i, &j| positions[i][axis].total_cmp(&positions[j][axis]));
    let at = match (cut.checked_sub(1), grains.get(cut)) {
        (Some(before), Some(&after)) => {
            0.5 * (positions[grains[before]][axis] + positions[after][axis])
        }
        _ => 0.5 * (bounds[axis][0] + bounds[axis][1]),
    };
    let (left, right) = grains.split_at_mut(cut);
    let (mut lo, mut hi) = (bounds, bounds);
    lo[axis][1] = at;
    hi[axis][0] = at;
    split(positions, left, lo, left_ranks, owner, boxes);
    split(positions, right, hi, ranks - left_ranks, owner, boxes);
}

/// Distance from `p` to the box `b` along one axis (0 inside).
fn gap(p: f64, b: [f64; 2]) -> f64 {
    (b[0] - p).max(p - b[1]).max(0.0)
}

/// The halo of the decomposition `owner`/`boxes` of `positions` with ghost cutoff `cutoff`
/// (m), the axes flagged in `periodic` wrapping with the lengths of `bounds`.
pub fn measure(
    positions: &[Vector3<f64>],
    bounds: DomainBox,
    periodic: [bool; 3],
    owner: &[usize],
    boxes: &[DomainBox],
    cutoff: f64,
) -> Halo {
    let shifts: Vec<Vector3<f64>> = images(bounds, periodic);
    let ranks = boxes.len();
    let mut senders = vec![false; ranks * ranks];
    let (mut ghosts, mut remote) = (0, 0);
    for (i, p) in positions.iter().enumerate() {
        for s in &shifts {
            let q = p + s;
            for (d, b) in boxes.iter().enumerate() {
                let own_copy = d == owner[i] && s.iter().all(|&x| x == 0.0);
                let dist2: f64 = (0..3).map(|k| gap(q[k], b[k]).powi(2)).sum();
                if own_copy || dist2 > cutoff * cutoff {
                    continue;
                }
                ghosts += 1;
                if d != owner[i] {
                    remote += 1;
                    senders[d * ranks + owner[i]] = true;
                }
            }
        }
    }
    let mut owned = vec![0; ranks];
    owner.iter().for_each(|&r| owned[r] += 1);
    Halo {
        ranks,
        max_owned: owned.into_iter().max().unwrap_or(0),
        ghosts,
        remote_ghosts: remote,
        messages: senders.into_iter().filter(|&x| x).count(),
    }
}

/// The share of `contacts` (grain pairs) whose grains belong to different ranks: the pairs a
/// decomposition computes on both sides when each rank sums its own grains' forces itself
/// (no reverse exchange), or sends back when each pair is computed once.
pub fn cross_rank_share(contacts: &[(usize, usize)], owner: &[usize]) -> f64 {
    let cross = contacts
        .iter()
        .filter(|&&(i, j)| owner[i] != owner[j])
        .count();
    cross as f64 / contacts.len().max(1) as f64
}

/// The periodic image shifts to try: 0 and ± the box length along every periodic axis.
fn images(bounds: DomainBox, periodic: [bool; 3]) -> Vec<Vector3<f64>> {
    let mut shifts = vec![Vector3::zeros()];
    for k in 0..3 {
        if !periodic[k] {
            continue;
        }
        let l = bounds[k][1] - bounds[k][0];
        let mut more = Vec::new();
        for s in &shifts {
            for sign in [-1.0, 1.0] {
                let mut t = *s;
                t[k] += sign * l;
                more.push(t);
            }
        }
        shifts.extend(more);
    }
    shifts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A simple cubic lattice of n³ points at unit spacing, centred in cells of [0, n]³.
    fn lattice(n: usize) -> Vec<Vector3<f64>> {
        let c = |i: usize| i as f64 + 0.5;
        (0..n * n * n)
            .map(|i| Vector3::new(c(i % n), c(i / n % n), c(i / (n * n))))
            .collect()
    }

    #[test]
    fn bisection_balances_any_rank_count() {
        let p = lattice(6);
        let bounds = [[0.0, 6.0]; 3];
        for ranks in [1, 2, 3, 5, 8] {
            let (owner, boxes) = bisect(&p, bounds, ranks);
            assert_eq!(boxes.len(), ranks);
            let mut owned = vec![0; ranks];
            owner.iter().for_each(|&r| owned[r] += 1);
            let (lo, hi) = (owned.iter().min().unwrap(), owned.iter().max().unwrap());
            assert!(hi - lo <= 216 / ranks / 2 + 1, "{ranks}: {owned:?}");
            for (i, q) in p.iter().enumerate() {
                let b = boxes[owner[i]];
                assert!(
                    (0..3).all(|k| gap(q[k], b[k]) == 0.0),
                    "grain {i} outside its box"
                );
            }
        }
    }

    #[test]
    fn contacts_across_a_cut_are_counted() {
        let p = lattice(4);
        let (owner, _) = bisect(&p, [[0.0, 4.0]; 3], 2);
        // nearest-neighbour contacts of the lattice: 3 · 4² · 3 = 144, of which the 16
        // across the middle plane join the two halves
        let near: Vec<(usize, usize)> = (0..p.len())
            .flat_map(|i| (i + 1..p.len()).map(move |j| (i, j)))
            .filter(|&(i, j)| ((p[i] - p[j]).norm() - 1.0).abs() < 1e-9)
            .collect();
        assert_eq!(near.len(), 144);
        assert!((cross_rank_share(&near, &owner) - 16.0 / 144.0).abs() < 1e-12);
    }

    #[test]
    fn a_slab_cut_of_a_lattice_has_one_layer_of_ghosts_each_way() {
        // 6³ lattice cut in two along one axis, cutoff 1 (one lattice layer)
        let p = lattice(6);
        let bounds = [[0.0, 6.0]; 3];
        let (owner, boxes) = bisect(&p, bounds, 2);
        let h = measure(&p, bounds, [false; 3], &owner, &boxes, 1.0);
        assert_eq!((h.ghosts, h.remote_ghosts, h.messages), (72, 72, 2));
        assert_eq!(h.bytes_per_step(), 72 * 120);
        // periodic along the cut axis: the far faces meet too, another layer each way
        let axis = (0..3).find(|&k| boxes[0][k][1] < 6.0).expect("a cut axis");
        let mut periodic = [false; 3];
        periodic[axis] = true;
        let h = measure(&p, bounds, periodic, &owner, &boxes, 1.0);
        assert_eq!((h.ghosts, h.messages), (144, 2));
        // one rank, periodic everywhere: only self-images, no messages
        let (owner, boxes) = bisect(&p, bounds, 1);
        let h = measure(&p, bounds, [true; 3], &owner, &boxes, 0.8);
        assert_eq!(h.remote_ghosts, 0);
        assert_eq!(h.messages, 0);
        // images within 0.8 of the box: a layer of 36 per face and a row of 6 per edge
        // (0.71 away); the corners' images are 0.87 away
        assert_eq!(h.ghosts, 6 * 36 + 12 * 6);
    }
}
