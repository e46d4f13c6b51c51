//! Barnes-Hut self-gravity (Barnes & Hut 1986): an octree whose nodes carry mass, centre of
//! mass and (optionally) the traceless quadrupole Q = Σ m (3 s sᵀ − |s|² 1); a node of side s whose
//! centre of mass lies at distance d from the grain and δ from the cell centre is used as a
//! multipole when d > s/θ + δ (θ the opening angle; the δ term guards against lopsided cells,
//! Salmon & Warren 1994), else opened.
//! Walks are grouped by leaf (Barnes 1990): each leaf builds one interaction list, valid for all
//! its grains, so a walk is shared by up to 8 grains. The tree is built serially in a fixed
//! order and each leaf's sums run in a fixed order, so the result does not depend on the number
//! of threads.

use super::direct::{Sources, pair_sum};
use nalgebra::Matrix3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use talus_core::dem::field::Field;
use talus_core::dem::particles::{Particles, Vec3};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Grains per leaf.
const LEAF: usize = 8;

/// Tree self-gravity.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tree {
    /// G in the config's units.
    pub gravitational_constant: f64,
    /// Opening angle θ.
    #[serde(default = "half")]
    pub opening_angle: f64,
    /// Include quadrupole moments.
    #[serde(default = "yes")]
    pub quadrupole: bool,
    /// Plummer softening for leaf (direct) interactions.
    #[serde(default)]
    pub softening: f64,
    /// Recompute every this many steps.
    #[serde(default = "one")]
    pub refresh_every: u64,
}

fn half() -> f64 {
    0.5
}
fn yes() -> bool {
    true
}
fn one() -> u64 {
    1
}

impl Tree {
    /// The defaults: opening angle 0.5, quadrupoles, no softening, every step.
    pub fn new(gravitational_constant: f64) -> Self {
        Self {
            gravitational_constant,
            opening_angle: half(),
            quadrupole: true,
            softening: 0.0,
            refresh_every: 1,
        }
    }
}

#[derive(Debug, Clone)]
struct Node {
    size: f64,
    /// distance from the centre of mass to the cell's geometric centre
    offset: f64,
    mass: f64,
    com: Vec3,
    quad: Matrix3<f64>,
    /// children (first index, count) into `nodes`, or none for a leaf
    children: Vec<u32>,
    /// grains of a leaf: range into `order`
    start: usize,
    end: usize,
}

struct Octree {
    nodes: Vec<Node>,
    order: Vec<usize>,
}

/// What a walk reads of a node, packed (48 bytes): centre of mass, the opening reach
/// s/θ + δ, the grain range and the children (a range of `WalkTree::children`).
#[derive(Clone, Copy)]
struct WalkNode {
    com: [f64; 3],
    reach: f64,
    start: u32,
    end: u32,
    first_child: u32,
    child_count: u32,
}

/// The octree as the walks see it, for one opening angle.
struct WalkTree {
    nodes: Vec<WalkNode>,
    children: Vec<u32>,
}

impl WalkTree {
    fn new(t: &Octree, opening_angle: f64) -> Self {
        let mut children = Vec::new();
        let nodes = t
            .nodes
            .iter()
            .map(|n| {
                let first_child = children.len() as u32;
                children.extend_from_slice(&n.children);
                WalkNode {
                    com: [n.com.x, n.com.y, n.com.z],
                    reach: n.size / opening_angle + n.offset,
                    start: n.start as u32,
                    end: n.end as u32,
                    first_child,
                    child_count: n.children.len() as u32,
                }
            })
            .collect();
        Self { nodes, children }
    }
}

fn build(p: &Particles) -> Octree {
    let n = p.len();
    let (lo, hi) = p.bounding_box();
    let centre = (lo + hi) * 0.5;
    let size = (hi - lo).max() * 1.000_001 + 1e-300;
    let mut t = Octree {
        nodes: Vec::new(),
        order: (0..n).collect(),
    };
    build_node(&mut t, p, 0, n, centre, size, 0);
    t
}

fn build_node(
    t: &mut Octree,
    p: &Particles,
    start: usize,
    end: usize,
    centre: Vec3,
    size: f64,
    depth: u32,
) -> u32 {
    let id = t.nodes.len() as u32;
    let (mut mass, mut mx) = (0.0, Vec3::zeros());
    for &k in &t.order[start..end] {
        mass += p.mass[k];
        mx += p.position[k] * p.mass[k];
    }
    let com = if mass > 0.0 { mx / mass } else { centre };
    let mut quad = Matrix3::zeros();
    for &k in &t.order[start..end] {
        let s = p.position[k] - com;
        quad += (s * s.transpose() * 3.0 - Matrix3::identity() * s.norm_squared()) * p.mass[k];
    }
    let offset = (com - centre).norm();
    t.nodes.push(Node {
        size,
        offset,
        mass,
        com,
        quad,
        children: Vec::new(),
        start,
        end,
    });
    if end - start <= LEAF || depth > 40 {
        return id;
    }
    // partition into octants by a stable counting sort
    let oct = |x: &Vec3| {
        ((x.x >= centre.x) as usize)
            | (((x.y >= centre.y) as usize) << 1)
            | (((x.z >= centre.z) as usize) << 2)
    };
    let mut buckets: [Vec<usize>; 8] = Default::default();
    for &k in &t.order[start..end] {
        buckets[oct(&p.position[k])].push(k);
    }
    let mut pos = start;
    let mut ranges = Vec::new();
    for (o, b) in buckets.iter().enumerate() {
        t.order[pos..pos + b.len()].copy_from_slice(b);
        ranges.push((o, pos, pos + b.len()));
        pos += b.len();
    }
    let mut children = Vec::new();
    for (o, s, e) in ranges {
        if e > s {
            let off = Vec3::new(
                if o & 1 != 0 { 0.25 } else { -0.25 },
                if o & 2 != 0 { 0.25 } else { -0.25 },
                if o & 4 != 0 { 0.25 } else { -0.25 },
            ) * size;
            children.push(build_node(t, p, s, e, centre + off, 0.5 * size, depth + 1));
        }
    }
    t.nodes[id as usize].children = children;
    id
}

/// The far (multipole) part of one leaf's interaction list: per node, its centre of mass
/// (x, y, z), mass and the six independent components of its traceless quadrupole
/// (Q_xx, Q_yy, Q_zz, Q_xy, Q_xz, Q_yz), packed in one record for a bounds-check-free sum.
#[derive(Default)]
struct FarList {
    nodes: Vec<[f64; 10]>,
}

impl FarList {
    fn push(&mut self, n: &Node) {
        let q = &n.quad;
        self.nodes.push([
            n.com.x,
            n.com.y,
            n.com.z,
            n.mass,
            q[(0, 0)],
            q[(1, 1)],
            q[(2, 2)],
            q[(0, 1)],
            q[(0, 2)],
            q[(1, 2)],
        ]);
    }

    /// Σ over the nodes of the monopole and (if `quadrupole`) quadrupole acceleration at `x`,
    /// without the factor G: with s = x − com, a = −M s/|s|³ + Q s/|s|⁵ − (5/2)(sᵀQs) s/|s|⁷.
    /// Fixed accumulator lanes keep the summation order independent of threads.
    #[inline]
    fn sum(&self, x: &Vec3, quadrupole: bool) -> Vec3 {
        const L: usize = 4;
        let (mut ax, mut ay, mut az) = ([0.0f64; L], [0.0f64; L], [0.0f64; L]);
        let chunks = self.nodes.chunks_exact(L);
        let rest = chunks.remainder();
        for c in chunks {
            for l in 0..L {
                let (fx, fy, fz) = far_term(&c[l], x, quadrupole);
                ax[l] += fx;
                ay[l] += fy;
                az[l] += fz;
            }
        }
        let mut a = Vec3::new(ax.iter().sum(), ay.iter().sum(), az.iter().sum());
        for r in rest {
            let (fx, fy, fz) = far_term(r, x, quadrupole);
            a += Vec3::new(fx, fy, fz);
        }
        a
    }
}

/// The acceleration of one far node (record as in [`FarList`]) at `x`, without G.
#[inline(always)]
fn far_term(r: &[f64; 10], x: &Vec3, quadrupole: bool) -> (f64, f64, f64) {
    let (sx, sy, sz) = (x.x - r[0], x.y - r[1], x.z - r[2]);
    let d2 = sx * sx + sy * sy + sz * sz;
    let inv = 1.0 / d2.sqrt();
    let inv2 = inv * inv;
    let inv3 = inv * inv2;
    let mono = -r[3] * inv3;
    let (mut fx, mut fy, mut fz) = (sx * mono, sy * mono, sz * mono);
    if quadrupole {
        let qx = r[4] * sx + r[7] * sy + r[8] * sz;
        let qy = r[7] * sx + r[5] * sy + r[9] * sz;
        let qz = r[8] * sx + r[9] * sy + r[6] * sz;
        let inv5 = inv3 * inv2;
        let c = 2.5 * (sx * qx + sy * qy + sz * qz) * inv5 * inv2;
        fx += qx * inv5 - sx * c;
        fy += qy * inv5 - sy * c;
        fz += qz * inv5 - sz * c;
    }
    (fx, fy, fz)
}

/// Reusable per-thread buffers of a leaf walk.
#[derive(Default)]
struct WalkScratch {
    far: FarList,
    near: Sources,
    stack: Vec<u32>,
}

impl Tree {
    /// Accelerations of the grains of one leaf, from one interaction list shared by the leaf
    /// (Barnes 1990): a node is used as a multipole when it is far enough from *every* grain of
    /// the leaf, i.e. when s/θ + δ is smaller than its distance to the leaf's bounding sphere.
    /// The near grains are copied into one contiguous list, so each grain's direct sum is a
    /// single vectorised loop.
    fn leaf_accelerations(
        &self,
        t: &Octree,
        w: &WalkTree,
        src: &Sources,
        p: &Particles,
        leaf: usize,
        scratch: &mut WalkScratch,
    ) -> Vec<(usize, Vec3)> {
        let g = self.gravitational_constant;
        let e2 = self.softening * self.softening;
        let lf = &t.nodes[leaf];
        let members = &t.order[lf.start..lf.end];
        let radius = members
            .iter()
            .map(|&k| (p.position[k] - lf.com).norm())
            .fold(0.0, f64::max);
        let WalkScratch { far, near, stack } = scratch;
        far.nodes.clear();
        near.clear();
        stack.clear();
        stack.push(0);
        let lc = lf.com;
        let (start, end) = (lf.start as u32, lf.end as u32);
        while let Some(id) = stack.pop() {
            let node = &w.nodes[id as usize];
            let encloses = node.start <= start && end <= node.end;
            let d = Vec3::new(node.com[0] - lc.x, node.com[1] - lc.y, node.com[2] - lc.z);
            let gap = d.norm() - radius;
            if !encloses && gap > 0.0 && node.reach < gap {
                far.push(&t.nodes[id as usize]);
            } else if node.child_count == 0 {
                near.extend_from(src, node.start as usize..node.end as usize);
            } else {
                let c = node.first_child as usize..(node.first_child + node.child_count) as usize;
                stack.extend(w.children[c].iter().rev());
            }
        }
        leaf_sums(far, near, members, p, [g, e2], self.quadrupole)
    }
}

talus_core::lane_kernel! {
    /// Every member's acceleration from the leaf's interaction list: its far nodes and its
    /// near grains (`constants` = [G, ε²]), compiled for the CPU's widest SIMD units.
    fn leaf_sums(
        far: &FarList,
        near: &Sources,
        members: &[usize],
        p: &Particles,
        constants: [f64; 2],
        quadrupole: bool,
    ) -> Vec<(usize, Vec3)> {
        let [g, e2] = constants;
        members
            .iter()
            .map(|&i| {
                let x = p.position[i];
                let a = far.sum(&x, quadrupole) * g + pair_sum(near, 0..near.x.len(), &x, g, e2);
                (i, a)
            })
            .collect()
    }
}

#[typetag::serde(name = "tree")]
impl Field for Tree {
    fn accelerations(&self, _time: f64, p: &Particles, acc: &mut [Vec3]) {
        if p.is_empty() {
            return;
        }
        let t = build(p);
        let walk = WalkTree::new(&t, self.opening_angle);
        let leaves: Vec<usize> = (0..t.nodes.len())
            .filter(|&k| t.nodes[k].children.is_empty())
            .collect();
        // sources in tree order: every leaf is a contiguous slice
        let src = Sources::gather(p, t.order.iter().copied());
        let parts: Vec<Vec<(usize, Vec3)>> = leaves
            .par_iter()
            .map_init(WalkScratch::default, |scratch, &l| {
                self.leaf_accelerations(&t, &walk, &src, p, l, scratch)
            })
            .collect();
        for (i, a) in parts.into_iter().flatten() {
            acc[i] = a;
        }
    }

    fn refresh_interval(&self) -> u64 {
        self.refresh_every
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Field,
        name: "tree",
        summary: "Barnes-Hut octree self-gravity with quadrupoles, opening angle theta",
        params: &[
            ParamSpec { name: "gravitational_constant", unit: "length^3/(mass time^2)", default: None, kind: ParamKind::positive(), description: "G" },
            ParamSpec { name: "opening_angle", unit: "rad", default: Some("0.5"), kind: ParamKind::Number { min: 0.0, max: 1.5, min_inclusive: false, max_inclusive: true }, description: "open nodes with size/distance >= theta" },
            ParamSpec { name: "quadrupole", unit: "", default: Some("true"), kind: ParamKind::Bool, description: "include quadrupole moments" },
            ParamSpec { name: "softening", unit: "length", default: Some("0.0"), kind: ParamKind::non_negative(), description: "Plummer softening of leaf interactions" },
            ParamSpec { name: "refresh_every", unit: "steps", default: Some("1"), kind: ParamKind::integer(1, 1_000_000_000), description: "recompute the field every n steps" },
        ],
        example: "model = \"tree\"\ngravitational_constant = 0.3183098861837907\nopening_angle = 0.5\nquadrupole = true\nsoftening = 0.0\nrefresh_every = 1",
    }
}
