//! The cell grid of a Verlet-list build: grains sorted by cell with a counting sort, and the
//! candidate pairs of a range of cells found over a half stencil (each pair of grains in the same
//! or adjacent cells once). Distances are minimum-image on periodic axes, exactly as
//! [`Boundary::displacement`] computes them.

use super::boundary::Boundary;
use super::particles::Particles;

/// A dense cell grid over the grains' bounding box (or the periodic box), grains sorted by
/// cell with a counting sort. Cells are at least `min_cell` wide; the cell size grows if the
/// box would need more than 8 cells per grain (e.g. a few grains flung far away).
pub(super) struct CellGrid {
    dims: [i64; 3],
    periodic: [bool; 3],
    start: Vec<u32>,
    order: Vec<u32>,
    /// (x, y, z, radius) of the grains in cell order
    packed: Vec<[f64; 4]>,
    /// a periodic axis with fewer than 3 cells makes the stencil visit a cell twice
    pub(super) needs_dedup: bool,
}

impl CellGrid {
    /// The grid of the grains `p` with cells at least `min_cell` wide (the periodic box's
    /// axes are tiled exactly).
    pub(super) fn new(p: &Particles, b: &Boundary, min_cell: f64) -> Self {
        let n = p.len();
        let (mut lo, mut hi) = p.bounding_box();
        let mut periodic = [false; 3];
        for k in 0..3 {
            if let Some([l, h]) = b.periodic[k] {
                lo[k] = l;
                hi[k] = h;
                periodic[k] = true;
            }
        }
        let mut size = min_cell.max(1e-300);
        let budget = (8 * n.max(1)) as f64;
        let count = |size: f64| -> [i64; 3] {
            [0, 1, 2].map(|k| (((hi[k] - lo[k]) / size).floor() as i64).max(1))
        };
        while count(size).iter().map(|&d| d as f64).product::<f64>() > budget {
            size *= 1.5;
        }
        let dims = count(size);
        // periodic axes: cells tile the box exactly; open axes: cells of width `size`
        let cell = [0, 1, 2].map(|k| {
            if periodic[k] {
                (hi[k] - lo[k]) / dims[k] as f64
            } else {
                size
            }
        });
        let needs_dedup = (0..3).any(|k| periodic[k] && dims[k] < 3);
        let ncell = (dims[0] * dims[1] * dims[2]) as usize;
        let mut cell_of = vec![0u32; n];
        let mut start = vec![0u32; ncell + 1];
        for (i, x) in p.position.iter().enumerate() {
            let c = [0, 1, 2]
                .map(|k| (((x[k] - lo[k]) / cell[k]).floor() as i64).clamp(0, dims[k] - 1));
            let id = ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as u32;
            cell_of[i] = id;
            start[id as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for (i, &c) in cell_of.iter().enumerate() {
            order[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        let packed = order
            .iter()
            .map(|&i| {
                let x = &p.position[i as usize];
                [x[0], x[1], x[2], p.radius[i as usize]]
            })
            .collect();
        Self {
            dims,
            periodic,
            start,
            order,
            packed,
            needs_dedup,
        }
    }

    /// The cells cut into `count` runs of about equal grain counts (the last run reaches the
    /// end); the runs cover every cell once, in order.
    pub(super) fn pieces(&self, count: usize) -> Vec<std::ops::Range<usize>> {
        let ncell = self.start.len() - 1;
        let n = *self.start.last().unwrap_or(&0) as usize;
        let cut = |k: usize| {
            if k == count {
                return ncell;
            }
            let target = n * k / count;
            self.start
                .partition_point(|&s| (s as usize) < target)
                .min(ncell)
        };
        (0..count).map(|k| cut(k)..cut(k + 1)).collect()
    }

    /// Push every pair (i < j) of grains within a_i + a_j + skin (minimum image, exactly as
    /// [`Boundary::displacement`] computes it) whose first cell is in `cells` (see
    /// [`CellGrid::for_each_cell_pair`]).
    pub(super) fn pairs_within(
        &self,
        cells: std::ops::Range<usize>,
        skin: f64,
        boundary: &Boundary,
        out: &mut Vec<(u32, u32)>,
    ) {
        // per axis: the period and half of it (infinite on open axes: never wraps)
        let len = [0, 1, 2].map(|k| boundary.periodic[k].map_or(f64::INFINITY, |[l, h]| h - l));
        let half = len.map(|l| 0.5 * l);
        let (packed, order) = (&self.packed[..], &self.order[..]);
        // grain `u` (cell-order position a) against those of `others`
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn against(
            a: usize,
            others: std::ops::Range<usize>,
            packed: &[[f64; 4]],
            order: &[u32],
            half: &[f64; 3],
            len: &[f64; 3],
            skin: f64,
            out: &mut Vec<(u32, u32)>,
        ) {
            let u = packed[a];
            for (w, &j) in packed[others.clone()].iter().zip(&order[others]) {
                let mut d2 = 0.0;
                for k in 0..3 {
                    let mut d = w[k] - u[k];
                    if d > half[k] {
                        d -= len[k];
                    } else if d < -half[k] {
                        d += len[k];
                    }
                    d2 += d * d;
                }
                let reach = u[3] + w[3] + skin;
                if d2 < reach * reach {
                    let i = order[a];
                    out.push(if i < j { (i, j) } else { (j, i) });
                }
            }
        }
        if self.needs_dedup {
            self.for_each_cell_pair(cells, |own, other| {
                for a in own.clone() {
                    let others = if own == other {
                        a + 1..own.end
                    } else {
                        other.clone()
                    };
                    against(a, others, packed, order, &half, &len, skin, out);
                }
            });
            return;
        }
        // rows of cells along x are contiguous in the cell order: the half stencil is the own
        // cell (after a) with the next cell in x, and four rows of three cells
        let d = self.dims;
        let span = |first: i64, last: i64| {
            self.start[first as usize] as usize..self.start[last as usize + 1] as usize
        };
        for id in cells {
            let own = self.start[id] as usize..self.start[id + 1] as usize;
            if own.is_empty() {
                continue;
            }
            let c = id as i64;
            let (cx, cy, cz) = (c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1]));
            // the own cell and the next in x (wrapped: not contiguous)
            let next = if cx + 1 < d[0] {
                Some(c + 1)
            } else if self.periodic[0] {
                Some(c + 1 - d[0])
            } else {
                None
            };
            for a in own.clone() {
                match next {
                    Some(q) if q == c + 1 => against(
                        a,
                        a + 1..span(q, q).end,
                        packed,
                        order,
                        &half,
                        &len,
                        skin,
                        out,
                    ),
                    Some(q) => {
                        against(a, a + 1..own.end, packed, order, &half, &len, skin, out);
                        against(a, span(q, q), packed, order, &half, &len, skin, out);
                    }
                    None => against(a, a + 1..own.end, packed, order, &half, &len, skin, out),
                }
            }
            for (dy, dz) in [(1, 0), (-1, 1), (0, 1), (1, 1)] {
                let wrap = |q: i64, k: usize| {
                    if (0..d[k]).contains(&q) {
                        Some(q)
                    } else if self.periodic[k] {
                        Some(q.rem_euclid(d[k]))
                    } else {
                        None
                    }
                };
                let (Some(y), Some(z)) = (wrap(cy + dy, 1), wrap(cz + dz, 2)) else {
                    continue;
                };
                let row = (z * d[1] + y) * d[0];
                // x from cx - 1 to cx + 1: one contiguous run inside, a wrapped cell apart
                let (lo, hi) = ((cx - 1).max(0), (cx + 1).min(d[0] - 1));
                let mut runs = [Some(span(row + lo, row + hi)), None];
                if self.periodic[0] && cx == 0 {
                    runs[1] = Some(span(row + d[0] - 1, row + d[0] - 1));
                } else if self.periodic[0] && cx == d[0] - 1 {
                    runs[1] = Some(span(row, row));
                }
                for run in runs.into_iter().flatten() {
                    if run.is_empty() {
                        continue;
                    }
                    for a in own.clone() {
                        against(a, run.clone(), packed, order, &half, &len, skin, out);
                    }
                }
            }
        }
    }

    /// Call `f(own, other)` for every non-empty cell in `cells` with itself and with each of
    /// its neighbours in the half stencil (13 of the 26; a neighbour may come twice when
    /// `needs_dedup`); the ranges are positions in the cell order (`order`, `packed`). Every
    /// pair of grains in the same or adjacent cells is then in exactly one call (the own
    /// cell's pairs: b after a).
    fn for_each_cell_pair(
        &self,
        cells: std::ops::Range<usize>,
        mut f: impl FnMut(std::ops::Range<usize>, std::ops::Range<usize>),
    ) {
        const HALF: [[i64; 3]; 13] = [
            [1, 0, 0],
            [-1, 1, 0],
            [0, 1, 0],
            [1, 1, 0],
            [-1, -1, 1],
            [0, -1, 1],
            [1, -1, 1],
            [-1, 0, 1],
            [0, 0, 1],
            [1, 0, 1],
            [-1, 1, 1],
            [0, 1, 1],
            [1, 1, 1],
        ];
        let d = self.dims;
        for id in cells {
            let c = id as i64;
            let (cx, cy, cz) = (c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1]));
            let own = self.start[id] as usize..self.start[id + 1] as usize;
            if own.is_empty() {
                continue;
            }
            f(own.clone(), own.clone());
            for off in HALF {
                let mut q = [cx + off[0], cy + off[1], cz + off[2]];
                let mut inside = true;
                for k in 0..3 {
                    if q[k] < 0 || q[k] >= d[k] {
                        if self.periodic[k] {
                            q[k] = q[k].rem_euclid(d[k]);
                        } else {
                            inside = false;
                        }
                    }
                }
                if !inside {
                    continue;
                }
                let nid = ((q[2] * d[1] + q[1]) * d[0] + q[0]) as usize;
                if nid == id {
                    continue;
                }
                let other = self.start[nid] as usize..self.start[nid + 1] as usize;
                if !other.is_empty() {
                    f(own.clone(), other);
                }
            }
        }
    }
}
