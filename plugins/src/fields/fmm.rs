//! Fast multipole self-gravity (Greengard & Rokhlin 1987) in the form of Dehnen (2000, 2002,
//! falcON): an octree with Cartesian multipoles about each cell's centre of mass, a dual-tree
//! walk whose every cell pair feeds both cells (so the net force vanishes to the expansion
//! error), local Taylor expansions passed down the tree, and direct sums between nearby
//! leaves. Cost O(N).
//!
//! Two cells A, B interact through their expansions when r_A + r_B < θ |z_A − z_B|, with r the
//! radius of the smallest sphere about the centre of mass that holds every grain of the cell;
//! the relative force error then falls roughly as θ^p with the order p. The walk lists the
//! cell pairs in one fixed order; the far field then runs per sink cell and the near field
//! per leaf in parallel, each summing its partners in list order, and the upward and downward
//! passes run depth by depth with the cells of one depth in parallel, so the result does not
//! depend on the number of threads. The near sums run in single precision with double
//! accumulation (`near`), which adds a relative force error of about 1e-6.

use super::cartesian::{F64x8, LaneKernels, Tables};
use super::direct::Sources;
use super::near::{NearBuffer, add_near_sums};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use talus_core::dem::field::Field;
use talus_core::dem::particles::{Particles, Vec3};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Fast multipole self-gravity.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fmm {
    /// G in the config's units.
    pub gravitational_constant: f64,
    /// Expansion order p (multipoles and local expansions to degree p).
    #[serde(default = "default_order")]
    pub order: usize,
    /// Opening parameter θ: cells interact by expansion when r_A + r_B < θ·distance.
    #[serde(default = "default_theta")]
    pub opening_angle: f64,
    /// Grains per leaf cell at most.
    #[serde(default = "default_leaf")]
    pub leaf_size: usize,
    /// Plummer softening of the direct (near) sums, length.
    #[serde(default)]
    pub softening: f64,
    /// Recompute every this many steps.
    #[serde(default = "one")]
    pub refresh_every: u64,
}

fn default_order() -> usize {
    4
}
fn default_theta() -> f64 {
    0.5
}
fn default_leaf() -> usize {
    32
}
fn one() -> u64 {
    1
}

impl Fmm {
    /// The defaults: order 4, θ = 0.5, 32 grains per leaf, no softening, every step.
    pub fn new(gravitational_constant: f64) -> Self {
        Self {
            gravitational_constant,
            order: default_order(),
            opening_angle: default_theta(),
            leaf_size: default_leaf(),
            softening: 0.0,
            refresh_every: 1,
        }
    }
}

/// One cell of the octree: its grains are `start..end` of the tree order.
#[derive(Debug, Clone, Copy)]
struct Cell {
    centre: [f64; 3],
    radius: f64,
    start: usize,
    end: usize,
    /// children: `first_child..first_child + child_count` of the cell list
    first_child: usize,
    child_count: usize,
    /// the leaves under this cell (itself for a leaf): `Octree::leaves[leaf_span.0..leaf_span.1]`
    leaf_span: (usize, usize),
}

impl Cell {
    fn is_leaf(&self) -> bool {
        self.child_count == 0
    }
    fn children(&self) -> std::ops::Range<usize> {
        self.first_child..self.first_child + self.child_count
    }
}

/// The octree with children stored contiguously (breadth-first per parent), the grains in
/// tree order, and the multipole and local coefficients of every cell.
struct Octree {
    cells: Vec<Cell>,
    order: Vec<usize>,
    /// the leaves in tree order
    leaves: Vec<usize>,
    src: Sources,
    multipoles: Vec<f64>,
    locals: Vec<f64>,
    /// the cells of each depth, root first: the build is breadth-first, so each depth's
    /// cells are one stretch of the cell list
    levels: Vec<std::ops::Range<usize>>,
    /// each cell's parent (the root's is itself)
    parent: Vec<usize>,
}

/// Octant of `x` about `c`, 0..8.
fn octant(x: &Vec3, c: &Vec3) -> usize {
    ((x.x >= c.x) as usize) | (((x.y >= c.y) as usize) << 1) | (((x.z >= c.z) as usize) << 2)
}

impl Octree {
    /// Sort the grains into cells of at most `leaf` grains (a stable counting sort per level,
    /// so the order depends only on the positions).
    fn build(p: &Particles, leaf: usize, terms: usize) -> Self {
        let (lo, hi) = p.bounding_box();
        let size = (hi - lo).max() * 1.000_001 + 1e-300;
        let mut t = Octree {
            cells: vec![Cell {
                centre: [0.0; 3],
                radius: 0.0,
                start: 0,
                end: p.len(),
                first_child: 0,
                child_count: 0,
                leaf_span: (0, 0),
            }],
            order: (0..p.len()).collect(),
            leaves: Vec::new(),
            src: Sources::default(),
            multipoles: Vec::new(),
            locals: Vec::new(),
            levels: Vec::new(),
            parent: Vec::new(),
        };
        let mut boxes = vec![((lo + hi) * 0.5, size, 0u32)];
        let mut next = 0;
        while next < t.cells.len() {
            let (centre, size, depth) = boxes[next];
            let (start, end) = (t.cells[next].start, t.cells[next].end);
            if end - start > leaf && depth < 40 {
                t.split(p, next, centre, size, depth, &mut boxes);
            }
            next += 1;
        }
        t.src = Sources::gather(p, t.order.iter().copied());
        // one extra row of zeros: the massless source that pads a short pass of lanes
        t.multipoles = vec![0.0; (t.cells.len() + 1) * terms];
        t.locals = vec![0.0; t.cells.len() * terms];
        t.measure_cells();
        t.list_leaves();
        t.list_levels(boxes.iter().map(|b| b.2));
        t
    }

    /// The stretch of cells of each depth (`depths`: each cell's, in cell order, never
    /// decreasing), and each cell's parent.
    fn list_levels(&mut self, depths: impl Iterator<Item = u32>) {
        let mut levels: Vec<std::ops::Range<usize>> = Vec::new();
        for (id, depth) in depths.enumerate() {
            match levels.get_mut(depth as usize) {
                Some(level) => level.end = id + 1,
                None => levels.push(id..id + 1),
            }
        }
        self.levels = levels;
        self.parent = (0..self.cells.len()).collect();
        for (id, c) in self.cells.iter().enumerate() {
            for ch in c.children() {
                self.parent[ch] = id;
            }
        }
    }

    /// Every leaf's own stretch of `out` (one entry per grain in tree order), for the leaves
    /// `leaves` in tree order.
    fn leaf_stretches<'a, T>(
        &self,
        leaves: &[usize],
        out: &'a mut [T],
    ) -> Vec<(usize, &'a mut [T])> {
        let mut rest = out;
        let mut offset = 0;
        let mut stretches = Vec::with_capacity(leaves.len());
        for &c in leaves {
            let cell = &self.cells[c];
            let tail = std::mem::take(&mut rest);
            let (_, from_leaf) = tail.split_at_mut(cell.start - offset);
            let (mine, after) = from_leaf.split_at_mut(cell.end - cell.start);
            stretches.push((c, mine));
            rest = after;
            offset = cell.end;
        }
        stretches
    }

    /// The leaves in tree order, and the run of them under every cell (a cell's grains are
    /// one stretch of the tree order, tiled by the leaves under it).
    fn list_leaves(&mut self) {
        self.leaves = (0..self.cells.len())
            .filter(|&c| self.cells[c].is_leaf())
            .collect();
        self.leaves.sort_unstable_by_key(|&c| self.cells[c].start);
        let starts: Vec<usize> = self.leaves.iter().map(|&c| self.cells[c].start).collect();
        for c in &mut self.cells {
            c.leaf_span = (
                starts.partition_point(|&s| s < c.start),
                starts.partition_point(|&s| s < c.end),
            );
        }
    }

    fn split(
        &mut self,
        p: &Particles,
        id: usize,
        centre: Vec3,
        size: f64,
        depth: u32,
        boxes: &mut Vec<(Vec3, f64, u32)>,
    ) {
        let (start, end) = (self.cells[id].start, self.cells[id].end);
        let mut buckets: [Vec<usize>; 8] = Default::default();
        for &k in &self.order[start..end] {
            buckets[octant(&p.position[k], &centre)].push(k);
        }
        let first_child = self.cells.len();
        let mut pos = start;
        for (o, bucket) in buckets.iter().enumerate() {
            if bucket.is_empty() {
                continue;
            }
            self.order[pos..pos + bucket.len()].copy_from_slice(bucket);
            let sign = |bit: usize| if o & bit != 0 { 0.25 } else { -0.25 };
            let child_centre = centre + Vec3::new(sign(1), sign(2), sign(4)) * size;
            self.cells.push(Cell {
                centre: [0.0; 3],
                radius: 0.0,
                start: pos,
                end: pos + bucket.len(),
                first_child: 0,
                child_count: 0,
                leaf_span: (0, 0),
            });
            boxes.push((child_centre, 0.5 * size, depth + 1));
            pos += bucket.len();
        }
        self.cells[id].first_child = first_child;
        self.cells[id].child_count = self.cells.len() - first_child;
    }

    /// Centre of mass and enclosing radius of every cell, from its grains.
    fn measure_cells(&mut self) {
        let s = &self.src;
        for c in &mut self.cells {
            let r = c.start..c.end;
            let mass: f64 = s.m[r.clone()].iter().sum();
            let moment = |v: &[f64]| -> f64 {
                v[r.clone()]
                    .iter()
                    .zip(&s.m[r.clone()])
                    .map(|(x, m)| x * m)
                    .sum::<f64>()
            };
            let inv = if mass > 0.0 { 1.0 / mass } else { 0.0 };
            c.centre = [moment(&s.x) * inv, moment(&s.y) * inv, moment(&s.z) * inv];
            c.radius = r
                .map(|k| {
                    let d = [
                        s.x[k] - c.centre[0],
                        s.y[k] - c.centre[1],
                        s.z[k] - c.centre[2],
                    ];
                    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                })
                .fold(0.0, f64::max);
        }
    }

    /// Multipoles of the leaves from their grains, then of every parent from its children:
    /// depth by depth from the deepest, the cells of one depth in parallel (a cell's children
    /// are all one depth below it), each summing its children in order, so the result does
    /// not depend on the number of threads.
    fn upward(&mut self, tab: &Tables) {
        let n = tab.len();
        let Octree {
            cells,
            src,
            multipoles,
            levels,
            ..
        } = self;
        for level in levels.iter().rev() {
            let (head, below) = multipoles.split_at_mut(level.end * n);
            let below = &*below;
            for_each_row(&mut head[level.start * n..], n, |k, m, scratch| {
                let id = level.start + k;
                upward_cell(cells, src, id, below, level.end, tab, scratch, m)
            });
        }
    }
}

/// The dual-tree walk, for one evaluation: it lists the cell pairs far enough apart to
/// exchange expansions and those summed directly, serially in a fixed order.
struct Walk<'a> {
    tree: &'a Octree,
    tab: &'a Tables,
    theta: f64,
    /// cell pairs (a, b) whose grains interact directly, (a, a) for a leaf with itself
    near: Vec<(u32, u32)>,
    /// cell pairs (a, b) that exchange expansions
    far: Vec<(u32, u32)>,
}

impl Walk<'_> {
    /// Every pair of cells, from the root's self-interaction down (an explicit stack keeps
    /// the order fixed and the depth unbounded).
    fn run(&mut self) {
        enum Job {
            Itself(usize),
            Pair(usize, usize),
        }
        let mut stack = vec![Job::Itself(0)];
        while let Some(job) = stack.pop() {
            match job {
                Job::Itself(a) => {
                    let kids = self.tree.cells[a].children();
                    if kids.is_empty() {
                        self.near.push((a as u32, a as u32));
                        continue;
                    }
                    for x in kids.clone().rev() {
                        for y in (x + 1..kids.end).rev() {
                            stack.push(Job::Pair(x, y));
                        }
                        stack.push(Job::Itself(x));
                    }
                }
                Job::Pair(a, b) => {
                    let (ca, cb) = (&self.tree.cells[a], &self.tree.cells[b]);
                    let r = [
                        ca.centre[0] - cb.centre[0],
                        ca.centre[1] - cb.centre[1],
                        ca.centre[2] - cb.centre[2],
                    ];
                    let dist = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                    let (na, nb) = (ca.end - ca.start, cb.end - cb.start);
                    let separated = ca.radius + cb.radius < self.theta * dist;
                    if separated && na * nb > 2 * self.tab.len() {
                        self.far.push((a as u32, b as u32));
                    } else if separated || (ca.is_leaf() && cb.is_leaf()) {
                        // few grains: the exact sum is cheaper than the expansions
                        self.near.push((a as u32, b as u32));
                    } else {
                        // open the larger cell (or the one that can be opened)
                        let open_a = !ca.is_leaf() && (cb.is_leaf() || ca.radius >= cb.radius);
                        let (split, other) = if open_a { (a, b) } else { (b, a) };
                        for ch in self.tree.cells[split].children().rev() {
                            stack.push(Job::Pair(ch, other));
                        }
                    }
                }
            }
        }
    }
}

impl Octree {
    /// The far field: every cell's local expansion from the multipoles of the cells it is
    /// paired with (each far pair feeds both cells). Cells in parallel, each summing its
    /// sources in list order, eight at a time in the lanes of the written-out kernels where
    /// the order has them; the result does not depend on the number of threads.
    fn far_field(&mut self, far: &[(u32, u32)], tab: &Tables) {
        let sources = partners_by_cell(far, self.cells.len());
        let n = tab.len();
        let (cells, multipoles) = (&self.cells, &self.multipoles);
        self.locals
            .par_chunks_mut(n)
            .zip(sources.par_iter())
            .enumerate()
            .filter(|(_, (_, list))| !list.is_empty())
            .for_each(|(a, (local, list))| {
                let sink = cells[a].centre;
                let offset = |b: u32| {
                    let z = cells[b as usize].centre;
                    [sink[0] - z[0], sink[1] - z[1], sink[2] - z[2]]
                };
                match tab.lane_kernels() {
                    Some(kernels) => m2l_in_lanes(kernels, n, list, &offset, multipoles, local),
                    None => {
                        let (mut d, mut taylor) = (vec![0.0; n], vec![0.0; n + 1]);
                        for &b in list {
                            tab.derivatives(offset(b), &mut taylor, &mut d);
                            let moments = &multipoles[b as usize * n..(b as usize + 1) * n];
                            tab.m2l_sink_by_table(&d, moments, local);
                        }
                    }
                }
            });
    }

    /// Local expansions passed down to the leaves and evaluated at their grains: the far-field
    /// ∇ψ and ψ per grain, in tree order. Depth by depth from the root's children, every
    /// cell of a depth in parallel adds its parent's expansion to its own; then the leaves
    /// evaluate theirs in parallel. Each sum is the same whatever the number of threads.
    fn downward(&mut self, tab: &Tables) -> Vec<[f64; 4]> {
        let n = tab.len();
        let Octree {
            cells,
            locals,
            levels,
            parent,
            ..
        } = self;
        for level in levels.iter().skip(1) {
            let (above, rest) = locals.split_at_mut(level.start * n);
            let above = &*above;
            for_each_row(&mut rest[..level.len() * n], n, |k, local, scratch| {
                let (id, p) = (level.start + k, parent[level.start + k]);
                let centres = [cells[id].centre, cells[p].centre];
                shift_down(centres, &above[p * n..(p + 1) * n], tab, scratch, local)
            });
        }
        let mut out = vec![[0.0; 4]; self.order.len()];
        let (cells, src, locals) = (&self.cells, &self.src, &self.locals);
        self.leaf_stretches(&self.leaves, &mut out)
            .into_par_iter()
            .with_min_len(4)
            .for_each_init(
                || vec![0.0; n],
                |scratch, (c, mine)| {
                    let l = &locals[c * n..(c + 1) * n];
                    evaluate_leaf(&cells[c], src, l, tab, scratch, mine)
                },
            );
        out
    }

    /// The near field: every leaf gathers the grains of its direct partners (those of its
    /// ancestors' near pairs included) into one buffer and sums it for each of its own grains,
    /// in f32 about the root's centre of mass (see `near`), adding to its own stretch of `out`.
    /// Leaves run in parallel, each in a fixed order, so the result does not depend on the
    /// number of threads.
    fn near_field(&self, near: &[(u32, u32)], eps2: f64, out: &mut [[f64; 4]]) {
        let (first, ranges) = self.near_ranges_by_leaf(near);
        let grains = NearBuffer::relative(&self.src, self.cells[0].centre);
        let leaves: Vec<usize> = self
            .leaves
            .iter()
            .copied()
            .filter(|&c| first[c + 1] > first[c])
            .collect();
        self.leaf_stretches(&leaves, out)
            .into_par_iter()
            .for_each_init(NearBuffer::default, |buffer, (c, mine)| {
                buffer.clear();
                for range in &ranges[first[c]..first[c + 1]] {
                    buffer.extend(&grains, range.clone());
                }
                let cell = &self.cells[c];
                add_near_sums(buffer, &grains, cell.start..cell.end, eps2 as f32, mine);
            });
    }
}

/// `f(k, row, scratch)` for every row `k` of `rows` (rows of `n` coefficients, one per cell
/// of a stretch of cells) in parallel, with one scratch row of `n` per worker; each row is
/// written by one call only, so the result does not depend on the number of threads.
fn for_each_row(rows: &mut [f64], n: usize, f: impl Fn(usize, &mut [f64], &mut [f64]) + Sync) {
    rows.par_chunks_mut(n)
        .with_min_len(8)
        .enumerate()
        .for_each_init(|| vec![0.0; n], |scratch, (k, row)| f(k, row, scratch));
}

talus_core::lane_kernel! {
    /// The multipole `m` of cell `id`: from its grains for a leaf, else from its children's
    /// multipoles (`below`, which starts at cell `offset`), compiled for the CPU's widest
    /// SIMD units.
    #[allow(clippy::too_many_arguments)]
    fn upward_cell(
        cells: &[Cell],
        s: &Sources,
        id: usize,
        below: &[f64],
        offset: usize,
        tab: &Tables,
        scratch: &mut [f64],
        m: &mut [f64],
    ) {
        let n = tab.len();
        let c = cells[id];
        m.fill(0.0);
        if c.is_leaf() {
            for k in c.start..c.end {
                let d = [
                    s.x[k] - c.centre[0],
                    s.y[k] - c.centre[1],
                    s.z[k] - c.centre[2],
                ];
                tab.add_point(s.m[k], d, scratch, m);
            }
        } else {
            for ch in c.children() {
                let z = cells[ch].centre;
                let t = [z[0] - c.centre[0], z[1] - c.centre[1], z[2] - c.centre[2]];
                let at = (ch - offset) * n;
                tab.shift(&below[at..at + n], t, false, scratch, m);
            }
        }
    }
}

talus_core::lane_kernel! {
    /// The local expansion of cell `id` completed with its parent's (`from`, shifted to the
    /// cell's centre; `centres` are the cell and its parent's), compiled for the CPU's
    /// widest SIMD units.
    fn shift_down(
        centres: [[f64; 3]; 2],
        from: &[f64],
        tab: &Tables,
        scratch: &mut [f64],
        local: &mut [f64],
    ) {
        let [z, c] = centres;
        let shift = [z[0] - c[0], z[1] - c[1], z[2] - c[2]];
        tab.shift(from, shift, true, scratch, local);
    }
}

talus_core::lane_kernel! {
    /// The far-field ∇ψ and ψ at the grains of leaf `c` from its local expansion `l`
    /// (`out`: the leaf's grains in tree order), compiled for the CPU's widest SIMD units.
    fn evaluate_leaf(
        c: &Cell,
        s: &Sources,
        l: &[f64],
        tab: &Tables,
        scratch: &mut [f64],
        out: &mut [[f64; 4]],
    ) {
        for (k, slot) in (c.start..c.end).zip(out.iter_mut()) {
            let e = [
                s.x[k] - c.centre[0],
                s.y[k] - c.centre[1],
                s.z[k] - c.centre[2],
            ];
            let (grad, psi) = tab.evaluate(l, e, scratch);
            *slot = [grad[0], grad[1], grad[2], psi];
        }
    }
}

impl Octree {
    /// The grains each leaf sums directly, as ranges of the tree order: a near pair (a, b)
    /// gives b's grains to every leaf under a and a's grains to every leaf under b, in the
    /// order of the near list (the walk meets each grain pair once, so they never overlap).
    /// Returns the ranges of leaf c at `ranges[first[c]..first[c + 1]]`.
    fn near_ranges_by_leaf(
        &self,
        near: &[(u32, u32)],
    ) -> (Vec<usize>, Vec<std::ops::Range<usize>>) {
        let leaves_under = |c: usize| {
            let (from, to) = self.cells[c].leaf_span;
            self.leaves[from..to].iter().copied()
        };
        let mut first = vec![0usize; self.cells.len() + 1];
        for &(a, b) in near {
            leaves_under(a as usize).for_each(|l| first[l + 1] += 1);
            if a != b {
                leaves_under(b as usize).for_each(|l| first[l + 1] += 1);
            }
        }
        for c in 0..self.cells.len() {
            first[c + 1] += first[c];
        }
        let mut next = first.clone();
        let mut ranges = vec![0..0; first[self.cells.len()]];
        let grains = |c: u32| self.cells[c as usize].start..self.cells[c as usize].end;
        for &(a, b) in near {
            for l in leaves_under(a as usize) {
                ranges[next[l]] = grains(b);
                next[l] += 1;
            }
            if a != b {
                for l in leaves_under(b as usize) {
                    ranges[next[l]] = grains(a);
                    next[l] += 1;
                }
            }
        }
        (first, ranges)
    }
}

/// Per cell, its partners in `pairs` in list order: (a, b) lists b for a and a for b, (a, a)
/// lists a once.
fn partners_by_cell(pairs: &[(u32, u32)], cells: usize) -> Vec<Vec<u32>> {
    let mut partners = vec![Vec::new(); cells];
    for &(a, b) in pairs {
        partners[a as usize].push(b);
        if a != b {
            partners[b as usize].push(a);
        }
    }
    partners
}

/// A sink's M2L from the sources `list`, eight per pass: the offsets and the multipoles go
/// into the lanes (a short last pass is padded with massless sources at unit distance), the
/// kernels run once per pass, and the lanes are summed into `local` in lane order.
fn m2l_in_lanes(
    pass: LaneKernels,
    n: usize,
    list: &[u32],
    offset: &dyn Fn(u32) -> [f64; 3],
    multipoles: &[f64],
    local: &mut [f64],
) {
    let padding = multipoles.len() / n - 1;
    let mut acc = vec![F64x8::default(); n];
    let (mut d, mut m) = (vec![F64x8::default(); n], vec![F64x8::default(); n]);
    for group in list.chunks(8) {
        // each lane vector is built whole and stored once (lane-by-lane scalar stores would
        // stall the kernel's vector loads that follow)
        let rows: [usize; 8] =
            std::array::from_fn(|k| group.get(k).map_or(padding, |&b| b as usize) * n);
        let offsets: [[f64; 3]; 8] =
            std::array::from_fn(|k| group.get(k).map_or([1.0, 0.0, 0.0], |&b| offset(b)));
        let r: [F64x8; 3] =
            std::array::from_fn(|axis| F64x8(std::array::from_fn(|k| offsets[k][axis])));
        for (t, mk) in m.iter_mut().enumerate() {
            *mk = F64x8(std::array::from_fn(|k| multipoles[rows[k] + t]));
        }
        pass(r, &mut d, &m, &mut acc);
    }
    for (l, a) in local.iter_mut().zip(&acc) {
        *l += a.0.iter().sum::<f64>();
    }
}

impl Fmm {
    /// The acceleration a = G ∇ψ and the potential φ = −G ψ of every grain, in input order.
    pub fn evaluate(&self, p: &Particles) -> (Vec<Vec3>, Vec<f64>) {
        if p.is_empty() {
            return (Vec::new(), Vec::new());
        }
        let tab = Tables::new(self.order.max(1));
        let mut tree = Octree::build(p, self.leaf_size.max(1), tab.len());
        tree.upward(&tab);
        let mut walk = Walk {
            tree: &tree,
            tab: &tab,
            theta: self.opening_angle,
            near: Vec::new(),
            far: Vec::new(),
        };
        walk.run();
        let Walk { near, far, .. } = walk;
        tree.far_field(&far, &tab);
        let mut sums = tree.downward(&tab);
        tree.near_field(&near, self.softening * self.softening, &mut sums);
        let g = self.gravitational_constant;
        let (mut acc, mut phi) = (vec![Vec3::zeros(); p.len()], vec![0.0; p.len()]);
        for (&k, s) in tree.order.iter().zip(&sums) {
            acc[k] = Vec3::new(s[0], s[1], s[2]) * g;
            phi[k] = -g * s[3];
        }
        (acc, phi)
    }
}

#[typetag::serde(name = "fmm")]
impl Field for Fmm {
    fn accelerations(&self, _time: f64, p: &Particles, acc: &mut [Vec3]) {
        let (a, _) = self.evaluate(p);
        acc.copy_from_slice(&a);
    }

    fn refresh_interval(&self) -> u64 {
        self.refresh_every
    }

    fn potential_energy(&self, p: &Particles) -> Option<f64> {
        let (_, phi) = self.evaluate(p);
        Some(super::self_energy(&phi, &p.mass))
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Field,
        name: "fmm",
        summary: "fast multipole self-gravity (Cartesian expansions, mutual dual-tree walk), O(N)",
        params: &[
            ParamSpec { name: "gravitational_constant", unit: "length^3/(mass time^2)", default: None, kind: ParamKind::positive(), description: "G" },
            ParamSpec { name: "order", unit: "", default: Some("4"), kind: ParamKind::integer(1, 10), description: "expansion order p" },
            ParamSpec { name: "opening_angle", unit: "", default: Some("0.5"), kind: ParamKind::Number { min: 0.0, max: 1.0, min_inclusive: false, max_inclusive: false }, description: "cells interact by expansion when r_A + r_B < theta * distance" },
            ParamSpec { name: "leaf_size", unit: "grains", default: Some("32"), kind: ParamKind::integer(1, 1_000_000), description: "grains per leaf cell at most" },
            ParamSpec { name: "softening", unit: "length", default: Some("0.0"), kind: ParamKind::non_negative(), description: "Plummer softening of the near sums" },
            ParamSpec { name: "refresh_every", unit: "steps", default: Some("1"), kind: ParamKind::integer(1, 1_000_000_000), description: "recompute the field every n steps" },
        ],
        example: "model = \"fmm\"\ngravitational_constant = 0.3183098861837907\norder = 4\nopening_angle = 0.5\nleaf_size = 32\nsoftening = 0.0\nrefresh_every = 1",
    }
}
