//! The contact pass: for one chunk of candidate pairs, which pairs touch, their geometry, every
//! slot of the contact law on the packed chunk, and the per-pair forces written back.
//!
//! The heavy arithmetic runs in loops over chunk lanes (struct-of-arrays) that the compiler
//! vectorises; gathers from and scatters to the grain and pair arrays are separate scalar
//! loops. Every lane computes exactly what the scalar [`contact_geometry`] computes (the same
//! IEEE operations in the same order).

use super::boundary::Boundary;
use super::contact::{ContactChunk, ContactHistory, ContactLaw, ContactWork, LANES, Lanes};
use super::particles::{Particles, Vec3};
use super::team::Disjoint;

/// Read-only view of the grain state the contact geometry needs.
#[derive(Clone, Copy)]
pub struct GrainView<'a> {
    /// Centres.
    pub position: &'a [Vec3],
    /// Velocities.
    pub velocity: &'a [Vec3],
    /// Angular velocities.
    pub spin: &'a [Vec3],
    /// Radii.
    pub radius: &'a [f64],
    /// Masses.
    pub mass: &'a [f64],
}

impl<'a> GrainView<'a> {
    /// The same view with every array cut to the grain count, so that one check of an index
    /// against that count covers every array (the compiler then drops the others).
    #[inline]
    fn trimmed(&self) -> Self {
        let n = self.position.len();
        Self {
            position: &self.position[..n],
            velocity: &self.velocity[..n],
            spin: &self.spin[..n],
            radius: &self.radius[..n],
            mass: &self.mass[..n],
        }
    }

    /// The view of a whole particle set.
    pub fn of(p: &'a Particles) -> Self {
        Self {
            position: &p.position,
            velocity: &p.velocity,
            spin: &p.spin,
            radius: &p.radius,
            mass: &p.mass,
        }
    }
}

/// Fill the geometric part of a contact record from the grains' state (for any pair with
/// distinct centres: a neck of a law with a reach has ξ ≤ 0); returns whether the grains
/// overlap (`c.active`).
pub fn contact_geometry(c: &mut ContactWork, p: &GrainView<'_>, b: &Boundary) -> bool {
    let (d, dist2) = separation(c.i, c.j, p, b);
    if dist2 == 0.0 {
        c.active = false;
        c.overlap = 0.0;
        return false;
    }
    let (i, j) = (c.i as usize, c.j as usize);
    let mut dv = p.velocity[i] - p.velocity[j];
    if let Some(rate) = b.strain_rate {
        // the mean field's relative velocity of j with respect to i is ε̇ ⊙ d
        for k in 0..3 {
            dv[k] -= rate[k] * d[k];
        }
    }
    let g = lane_geometry(&GeometryIn {
        d: [d[0], d[1], d[2]],
        dist2,
        radius: [p.radius[i], p.radius[j]],
        mass: [p.mass[i], p.mass[j]],
        dv: dv.into(),
        spin_i: p.spin[i].into(),
        spin_j: p.spin[j].into(),
    });
    c.active = g.overlap > 0.0;
    c.normal = g.normal.into();
    c.overlap = g.overlap;
    c.overlap_rate = g.overlap_rate;
    c.radius_i = p.radius[i];
    c.radius_j = p.radius[j];
    c.effective_radius = g.effective_radius;
    c.effective_mass = g.effective_mass;
    c.rolling_inertia = g.rolling_inertia;
    c.lever_i = g.lever[0];
    c.lever_j = g.lever[1];
    c.tangential_velocity = g.tangential_velocity.into();
    c.relative_spin = g.relative_spin.into();
    c.active
}

/// Minimum-image displacement from grain i to grain j and its squared length.
#[inline(always)]
fn separation(i: u32, j: u32, p: &GrainView<'_>, b: &Boundary) -> (Vec3, f64) {
    let d = b.displacement(&p.position[i as usize], &p.position[j as usize]);
    (d, d.norm_squared())
}

/// Whether grains i and j at squared distance `dist2` overlap (coincident centres do not
/// count: they have no normal).
#[inline(always)]
fn touching(i: u32, j: u32, dist2: f64, p: &GrainView<'_>) -> bool {
    let reach = p.radius[i as usize] + p.radius[j as usize];
    (dist2 < reach * reach) & (dist2 != 0.0)
}

/// What the geometry of a touching pair is computed from.
struct GeometryIn {
    /// x_j − x_i (minimum image).
    d: [f64; 3],
    /// |d|².
    dist2: f64,
    /// (a_i, a_j).
    radius: [f64; 2],
    /// (m_i, m_j).
    mass: [f64; 2],
    /// v_i − v_j.
    dv: [f64; 3],
    spin_i: [f64; 3],
    spin_j: [f64; 3],
}

/// The geometry of a touching pair (the inputs of the contact slots).
struct GeometryOut {
    normal: [f64; 3],
    overlap: f64,
    overlap_rate: f64,
    effective_radius: f64,
    effective_mass: f64,
    rolling_inertia: f64,
    /// (ℓ_i, ℓ_j).
    lever: [f64; 2],
    tangential_velocity: [f64; 3],
    relative_spin: [f64; 3],
}

/// The geometry of one touching pair, written lane-friendly (no branches, no calls) so that a
/// loop over lanes vectorises.
#[inline(always)]
fn lane_geometry(g: &GeometryIn) -> GeometryOut {
    let [ai, aj] = g.radius;
    let [mi, mj] = g.mass;
    let reach = ai + aj;
    let dist = g.dist2.sqrt();
    let inv = 1.0 / dist;
    let n = [g.d[0] * inv, g.d[1] * inv, g.d[2] * inv];
    let overlap = reach - dist;
    let (li, lj) = (ai - 0.5 * overlap, aj - 0.5 * overlap);
    let dv = g.dv;
    let s = [0, 1, 2].map(|k| g.spin_i[k] * li + g.spin_j[k] * lj);
    let cross = [
        s[1] * n[2] - s[2] * n[1],
        s[2] * n[0] - s[0] * n[2],
        s[0] * n[1] - s[1] * n[0],
    ];
    let v_rel = [dv[0] + cross[0], dv[1] + cross[1], dv[2] + cross[2]];
    // I + m a² = 1.4 m a² for a solid sphere about its contact point
    let (ri, rj) = (1.4 * mi * ai * ai, 1.4 * mj * aj * aj);
    let along = v_rel[0] * n[0] + v_rel[1] * n[1] + v_rel[2] * n[2];
    GeometryOut {
        normal: n,
        overlap,
        overlap_rate: dv[0] * n[0] + dv[1] * n[1] + dv[2] * n[2],
        effective_radius: ai * aj / reach,
        effective_mass: mi * mj / (mi + mj),
        rolling_inertia: ri * rj / (ri + rj),
        lever: [li, lj],
        tangential_velocity: [0, 1, 2].map(|k| v_rel[k] - n[k] * along),
        relative_spin: [0, 1, 2].map(|k| g.spin_i[k] - g.spin_j[k]),
    }
}

/// The largest overlap ratio seen and where (a pair or grain index; `usize::MAX`: none).
/// Merging keeps the larger ratio and, on ties, the lower index, so the result does not depend
/// on how the work was split between threads.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Worst {
    pub(crate) ratio: f64,
    pub(crate) index: usize,
}

impl Default for Worst {
    fn default() -> Self {
        Self {
            ratio: 0.0,
            index: usize::MAX,
        }
    }
}

impl Worst {
    pub(crate) fn merge(self, o: Self) -> Self {
        if o.ratio > self.ratio || (o.ratio == self.ratio && o.index < self.index) {
            o
        } else {
            self
        }
    }
}

/// Contact count and worst overlap (index into the pair list) of a set of chunks.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ChunkTally {
    pub(crate) contacts: usize,
    pub(crate) worst: Worst,
}

impl ChunkTally {
    pub(crate) fn merge(self, o: Self) -> Self {
        Self {
            contacts: self.contacts + o.contacts,
            worst: self.worst.merge(o.worst),
        }
    }
}

/// Per-grain inputs of the touching pairs of a chunk, gathered lane by lane.
#[derive(Debug, Clone)]
struct Gathered {
    d: [Lanes; 3],
    dist2: Lanes,
    mass_i: Lanes,
    mass_j: Lanes,
    dv: [Lanes; 3],
    spin_i: [Lanes; 3],
    spin_j: [Lanes; 3],
}

/// Per-thread scratch for one chunk: the chunk's touching contacts, packed, so that every slot
/// pass runs over a few kilobytes that stay in the L1 cache.
#[derive(Debug)]
pub(crate) struct ChunkScratch {
    chunk: Box<ContactChunk>,
    inputs: Box<Gathered>,
    /// chunk indices of the touching pairs
    slot: [u32; LANES],
}

/// What the engine remembers of a chunk between evaluations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ChunkState {
    /// Bit k: pair k of the chunk touched at the last evaluation (or may hold a force or a
    /// spring: every pair's bit set when unknown, e.g. after a list rebuild).
    pub(crate) touching_mask: u64,
    /// Touching pairs at the last evaluation (the chunk's cost estimate).
    pub(crate) touching: u32,
}

impl ChunkState {
    /// The state of a chunk of `len` pairs whose records are unknown.
    pub(crate) fn unknown(len: usize) -> Self {
        Self {
            touching_mask: if len >= 64 {
                u64::MAX
            } else {
                (1u64 << len) - 1
            },
            touching: len as u32,
        }
    }
}

impl ChunkScratch {
    pub(crate) fn new() -> Self {
        let z = [0.0; LANES];
        Self {
            chunk: ContactChunk::boxed(),
            inputs: Box::new(Gathered {
                d: [z; 3],
                dist2: z,
                mass_i: z,
                mass_j: z,
                dv: [z; 3],
                spin_i: [z; 3],
                spin_j: [z; 3],
            }),
            slot: [0; LANES],
        }
    }

    /// Evaluate one chunk of at most [`LANES`] candidate pairs (`first` is the index of
    /// `pairs[0]` in the pair list): which touch, their geometry, every slot of `law`, and the
    /// per-pair forces and histories written back. Pairs out of contact get zero force and
    /// lose their history; `state` says which pairs touched last time and is updated.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate(
        &mut self,
        law: &ContactLaw,
        pairs: &[(u32, u32)],
        out: PairOutputs<'_, '_>,
        state: &mut ChunkState,
        p: &GrainView<'_>,
        b: &Boundary,
        dt: f64,
        first: usize,
    ) -> ChunkTally {
        chunk_pass_lanes(self, law, pairs, out, state, p, b, dt, first)
    }
}

crate::lane_kernel! {
    /// The body of [`ChunkScratch::evaluate`], compiled for the CPU's widest SIMD units.
    #[allow(clippy::too_many_arguments)]
    fn chunk_pass_lanes(
        this: &mut ChunkScratch,
        law: &ContactLaw,
        pairs: &[(u32, u32)],
        out: PairOutputs<'_, '_>,
        state: &mut ChunkState,
        p: &GrainView<'_>,
        b: &Boundary,
        dt: f64,
        first: usize,
    ) -> ChunkTally {
        let PairOutputs {
            history,
            mut records,
            cross_slot,
            cross_out,
            sums,
        } = out;
        assert!(
            pairs.len() <= LANES
                && history.len() == pairs.len()
                && cross_slot.len() == pairs.len()
                && records.as_ref().is_none_or(|r| {
                    [r.normal_force.len(), r.active.len(), r.forces.len()] == [pairs.len(); 3]
                })
        );
        let p = &p.trimmed();
        let n = p.position.len();
        let sums_len = sums.force.len();
        let sums_torque = &mut sums.torque[..sums_len];
        let g = &mut *this.inputs;
        // 1. which pairs touch (and, for a law with a reach, which formed contacts still
        //    hold a neck): their indices are packed, overlapping pairs first
        let (touching, m, now) = if law.reaches() {
            detect_with_reach(g, &mut this.slot, law, pairs, history, p, b)
        } else {
            let (m, now) = detect(g, &mut this.slot, pairs, p, b);
            (m, m, now)
        };
        if let Some(r) = records.as_mut() {
            for (k, a) in r.active.iter_mut().enumerate() {
                *a = now >> k & 1 == 1;
            }
        }
        // 2. pairs that separated since the last evaluation: their springs are forgotten and
        //    they leave their cross slots (the others out of contact are zero already, and are
        //    not touched)
        let mut opened = state.touching_mask & !now;
        while opened != 0 {
            let k = opened.trailing_zeros() as usize;
            opened &= opened - 1;
            history[k] = ContactHistory::default();
            if cross_slot[k] != u32::MAX {
                // SAFETY: a cross slot belongs to one pair, evaluated by one member
                unsafe { cross_out.write(cross_slot[k] as usize, [Vec3::zeros(); 2]) };
            }
        }
        state.touching_mask = now;
        state.touching = m as u32;
        // 3. touching pairs: gather the grains' state and the springs lane by lane ...
        let ch = &mut *this.chunk;
        ch.len = m;
        ch.necks = m - touching;
        let keeps_memory = law.memory_len() > 0;
        for c in 0..m {
            let k = this.slot[c] as usize;
            let (i, j) = pairs[k];
            let (iu, ju) = (i as usize, j as usize);
            // true since step 1; said again here so that the compiler drops the per-array checks
            assert!(iu < n && ju < n);
            ch.i[c] = i;
            ch.j[c] = j;
            ch.radius_i[c] = p.radius[iu];
            ch.radius_j[c] = p.radius[ju];
            g.mass_i[c] = p.mass[iu];
            g.mass_j[c] = p.mass[ju];
            let dv = p.velocity[iu] - p.velocity[ju];
            let h = &history[k];
            for a in 0..3 {
                g.dv[a][c] = dv[a];
                g.spin_i[a][c] = p.spin[iu][a];
                g.spin_j[a][c] = p.spin[ju][a];
                ch.spring[a][c] = h.tangential[a];
                ch.rolling_spring[a][c] = h.rolling[a];
            }
            if keeps_memory {
                for (row, x) in ch.memory.iter_mut().zip(&h.memory) {
                    row[c] = *x;
                }
            }
        }
        // a deforming cell: add the mean field's relative velocity, −ε̇ ⊙ d to v_i − v_j (a
        // separate loop, so that a fixed domain keeps its arithmetic to the bit)
        if let Some(rate) = b.strain_rate {
            for ((dv, d), r) in g.dv.iter_mut().zip(&g.d).zip(rate) {
                for c in 0..m {
                    dv[c] -= r * d[c];
                }
            }
        }
        // ... then the geometry in one vectorisable loop
        for c in 0..m {
            let o = lane_geometry(&GeometryIn {
                d: [g.d[0][c], g.d[1][c], g.d[2][c]],
                dist2: g.dist2[c],
                radius: [ch.radius_i[c], ch.radius_j[c]],
                mass: [g.mass_i[c], g.mass_j[c]],
                dv: [g.dv[0][c], g.dv[1][c], g.dv[2][c]],
                spin_i: [g.spin_i[0][c], g.spin_i[1][c], g.spin_i[2][c]],
                spin_j: [g.spin_j[0][c], g.spin_j[1][c], g.spin_j[2][c]],
            });
            for a in 0..3 {
                ch.normal[a][c] = o.normal[a];
                ch.tangential_velocity[a][c] = o.tangential_velocity[a];
                ch.relative_spin[a][c] = o.relative_spin[a];
            }
            ch.overlap[c] = o.overlap;
            ch.overlap_rate[c] = o.overlap_rate;
            ch.effective_radius[c] = o.effective_radius;
            ch.effective_mass[c] = o.effective_mass;
            ch.rolling_inertia[c] = o.rolling_inertia;
            ch.lever_i[c] = o.lever[0];
            ch.lever_j[c] = o.lever[1];
        }
        // 4. every slot of the law
        law.evaluate_chunk(ch, dt);
        // 5. per-pair forces in a vectorisable loop (into the gather scratch, now free) ...
        let (force, torque_i, torque_j) = (&mut g.d, &mut g.spin_i, &mut g.spin_j);
        let (normal_force, overlap_ratio) = (&mut g.dist2, &mut g.mass_i);
        for c in 0..m {
            normal_force[c] = ch.repulsive[c] - ch.cohesion[c];
            let f = lane_pair_force(
                [ch.normal[0][c], ch.normal[1][c], ch.normal[2][c]],
                normal_force[c],
                [
                    ch.tangential[0][c],
                    ch.tangential[1][c],
                    ch.tangential[2][c],
                ],
                [ch.rolling[0][c], ch.rolling[1][c], ch.rolling[2][c]],
                [ch.lever_i[c], ch.lever_j[c]],
            );
            // overlap / smaller radius, for the watchdog
            overlap_ratio[c] = ch.overlap[c] / ch.radius_i[c].min(ch.radius_j[c]);
            for a in 0..3 {
                force[a][c] = f.force[a];
                torque_i[a][c] = f.torque_i[a];
                torque_j[a][c] = f.torque_j[a];
            }
        }
        // ... scattered to the pair list with the springs, and the overlap watchdog
        let mut tally = ChunkTally {
            contacts: m,
            ..Default::default()
        };
        for c in 0..m {
            let k = this.slot[c] as usize;
            let v = |x: &[Lanes; 3]| Vec3::new(x[0][c], x[1][c], x[2][c]);
            let h = &mut history[k];
            h.tangential = v(&ch.spring);
            h.rolling = v(&ch.rolling_spring);
            h.formed = true;
            if keeps_memory {
                h.memory = std::array::from_fn(|r| ch.memory[r][c]);
            }
            let (f, ti, tj) = (v(force), v(torque_i), v(torque_j));
            if let Some(r) = records.as_mut() {
                r.normal_force[k] = normal_force[c];
                r.forces[k] = [f, ti, tj];
            }
            // the block's own sums, in list order: i always lies in the block, j when it does;
            // what the pair does to a j in a later block waits in its cross slot
            let (i, j) = pairs[k];
            let li = (i - sums.first) as usize;
            sums.force[li] += f;
            sums_torque[li] += ti;
            let lj = j.wrapping_sub(sums.first) as usize;
            if lj < sums_len {
                sums.force[lj] -= f;
                sums_torque[lj] += tj;
            } else {
                // SAFETY: a cross slot belongs to one pair, evaluated by one member
                unsafe { cross_out.write(cross_slot[k] as usize, [f, tj]) };
            }
            // k increases, so a strict comparison keeps the lowest index on ties
            let ratio = overlap_ratio[c];
            if ratio > tally.worst.ratio {
                tally.worst = Worst {
                    ratio,
                    index: first + k,
                };
            }
        }
        tally
    }
}

/// Step 1 of a chunk for a law without reach: which pairs overlap, branch-free (whether a
/// pair touches is close to a coin toss in a dense bed, so a branch would be mispredicted
/// often). The indices of the touching pairs go to `slot`, their separations to `g`; returns
/// their count and the mask of touching pairs.
#[inline(always)]
fn detect(
    g: &mut Gathered,
    slot: &mut [u32; LANES],
    pairs: &[(u32, u32)],
    p: &GrainView<'_>,
    b: &Boundary,
) -> (usize, u64) {
    let n = p.position.len();
    let mut m = 0;
    let mut now = 0u64;
    for (k, &(i, j)) in pairs.iter().enumerate() {
        assert!(
            (i as usize) < n && (j as usize) < n,
            "pair ({i}, {j}) out of range"
        );
        let (d, dist2) = separation(i, j, p, b);
        let on = touching(i, j, dist2, p);
        slot[m] = k as u32;
        for a in 0..3 {
            g.d[a][m] = d[a];
        }
        g.dist2[m] = dist2;
        m += usize::from(on);
        now |= u64::from(on) << k;
    }
    (m, now)
}

/// Step 1 for a law with a reach: the overlapping pairs as in [`detect`], then the formed
/// contacts whose gap is still within the law's reach (necks), packed after them. Returns
/// (overlapping, all, mask).
#[allow(clippy::too_many_arguments)]
fn detect_with_reach(
    g: &mut Gathered,
    slot: &mut [u32; LANES],
    law: &ContactLaw,
    pairs: &[(u32, u32)],
    history: &[ContactHistory],
    p: &GrainView<'_>,
    b: &Boundary,
) -> (usize, usize, u64) {
    let n = p.position.len();
    let (mut m, mut now) = (0, 0u64);
    let mut necks = [(0u32, Vec3::zeros(), 0.0f64); LANES];
    let mut count = 0;
    for (k, &(i, j)) in pairs.iter().enumerate() {
        assert!(
            (i as usize) < n && (j as usize) < n,
            "pair ({i}, {j}) out of range"
        );
        let (d, dist2) = separation(i, j, p, b);
        if touching(i, j, dist2, p) {
            slot[m] = k as u32;
            for a in 0..3 {
                g.d[a][m] = d[a];
            }
            g.dist2[m] = dist2;
            m += 1;
            now |= 1 << k;
        } else if history[k].formed && dist2 != 0.0 {
            let (ai, aj) = (p.radius[i as usize], p.radius[j as usize]);
            let reach = ai + aj + law.reach(ai * aj / (ai + aj));
            if dist2 < reach * reach {
                necks[count] = (k as u32, d, dist2);
                count += 1;
                now |= 1 << k;
            }
        }
    }
    for (q, (k, d, dist2)) in necks[..count].iter().enumerate() {
        slot[m + q] = *k;
        for a in 0..3 {
            g.d[a][m + q] = d[a];
        }
        g.dist2[m + q] = *dist2;
    }
    (m, m + count, now)
}

/// Where the contact pass writes the results of one chunk's pairs.
pub(crate) struct PairOutputs<'a, 's> {
    /// The pairs' springs.
    pub(crate) history: &'a mut [ContactHistory],
    /// The pairs' force records, when this evaluation keeps them.
    pub(crate) records: Option<PairRecords<'a>>,
    /// The pairs' slots in the cross lists ([`super::neighbor::NeighborList::cross_slot`]).
    pub(crate) cross_slot: &'a [u32],
    /// Per cross slot: (force on i, torque on j) of the pair, zero out of contact.
    pub(crate) cross_out: Disjoint<'a, [Vec3; 2]>,
    /// The running force and torque sums of the pairs' grain block.
    pub(crate) sums: &'a mut BlockSums<'s>,
}

/// The force records of a chunk's pairs, for measurements and checkpoints (the integration
/// does not read them). `normal_force` and `forces` are only written where `active` is set.
pub(crate) struct PairRecords<'a> {
    /// Whether each pair touches.
    pub(crate) active: &'a mut [bool],
    /// The pairs' signed normal forces (positive = repulsive).
    pub(crate) normal_force: &'a mut [f64],
    /// The pairs' (force on i, torque on i, torque on j).
    pub(crate) forces: &'a mut [[Vec3; 3]],
}

/// Force and torque sums on the grains of one block ([`super::neighbor::GRAIN_BLOCK`]) from
/// the block's own pairs, added in list order.
pub(crate) struct BlockSums<'a> {
    /// Index of the block's first grain.
    pub(crate) first: u32,
    /// Per grain of the block: the force sum.
    pub(crate) force: &'a mut [Vec3],
    /// Per grain of the block: the torque sum.
    pub(crate) torque: &'a mut [Vec3],
}

/// The net effect of one contact on its two grains.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairForce {
    /// Whether the grains were in contact.
    pub active: bool,
    /// Signed normal force (positive = repulsive).
    pub normal_force: f64,
    /// Force on i (on j: the opposite).
    pub force: Vec3,
    /// Torque on i.
    pub torque_i: Vec3,
    /// Torque on j.
    pub torque_j: Vec3,
}

/// A pair force on components.
struct LanePairForce {
    force: [f64; 3],
    torque_i: [f64; 3],
    torque_j: [f64; 3],
}

/// The force on i and the torques of a contact from its normal n̂, signed normal force F_n,
/// tangential force, rolling torque and lever arms (ℓ_i, ℓ_j); lane-friendly.
#[inline(always)]
fn lane_pair_force(
    n: [f64; 3],
    normal_force: f64,
    t: [f64; 3],
    rolling: [f64; 3],
    lever: [f64; 2],
) -> LanePairForce {
    let arm = [
        n[1] * t[2] - n[2] * t[1],
        n[2] * t[0] - n[0] * t[2],
        n[0] * t[1] - n[1] * t[0],
    ];
    LanePairForce {
        force: [0, 1, 2].map(|k| -n[k] * normal_force + t[k]),
        torque_i: [0, 1, 2].map(|k| arm[k] * lever[0] + rolling[k]),
        torque_j: [0, 1, 2].map(|k| arm[k] * lever[1] - rolling[k]),
    }
}
