//! Direct sums between stretches of grains in single precision, accumulated in double, each
//! pair of grains computed once for both (Newton's third law): the kernel of `direct-f32`.
//!
//! The grains are copied once per evaluation as f32 coordinates measured from an origin (the
//! centre of mass), so that a difference x_j − x_i carries an absolute error of about 1e-7 of
//! the body's size whatever the absolute coordinates are. For one pair of grains i, j
//! (d = x_j − x_i, r² = |d|² + ε²) the sums [Σ m d / r³, Σ m / r] gain m_j [d / r³, 1 / r] at i
//! and m_i [−d / r³, 1 / r] at j: the distance, the inverse root and 1/r³ are computed once
//! for both. Each sink grain runs over the sources in f32 lanes (eight with AVX2 + FMA, chosen
//! at run time; a portable loop otherwise); its own sums stay in lanes and are reduced in
//! f64, the sources' sums are f32 arrays updated lane-wise and added in f64 at the end. Each
//! pair of stretches goes into its own slab, so the result depends only on the order of the
//! grains and of the pairs, never on the number of threads. (The one-sided kernel of `near`,
//! two sinks per load over a long gathered buffer, does as many pairs per second but counts
//! each twice; with `fmm`'s many small leaf pairs this one measured slower, so `fmm` keeps
//! that one.)

use super::direct::Sources;
use rayon::prelude::*;
use std::ops::Range;

/// Single-precision grains: f32 coordinates relative to an origin, and masses, with
/// [`LANES`] massless grains of padding at the end.
#[derive(Debug, Default, Clone)]
pub(super) struct Grains {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    m: Vec<f32>,
}

impl Grains {
    /// Every source of `src`, measured from `origin`, and [`LANES`] massless grains at the
    /// origin after them (so that a kernel's last vector of sources never reads past the end).
    pub(super) fn relative(src: &Sources, origin: [f64; 3]) -> Self {
        let pad = std::iter::repeat_n(0.0, LANES);
        let rel = |v: &[f64], o: f64| {
            v.iter()
                .map(|&c| (c - o) as f32)
                .chain(pad.clone())
                .collect()
        };
        Grains {
            x: rel(&src.x, origin[0]),
            y: rel(&src.y, origin[1]),
            z: rel(&src.z, origin[2]),
            m: src.m.iter().map(|&m| m as f32).chain(pad.clone()).collect(),
        }
    }

    /// The grains, without the padding.
    fn len(&self) -> usize {
        self.x.len() - LANES
    }
}

/// The sources' running sums of one cell pair, f32, one array per component (x, y, z of
/// Σ m d / r³ and Σ m / r), indexed from the first source. Kept between pairs as scratch.
#[derive(Debug, Default)]
struct SourceSums {
    s: [Vec<f32>; 4],
}

impl SourceSums {
    /// Zeroed sums for `n` sources and a padding of [`LANES`] (a kernel's last vector, which
    /// may start anywhere, writes its unused lanes there).
    fn reset(&mut self, n: usize) {
        for v in &mut self.s {
            v.clear();
            v.resize(n + LANES, 0.0);
        }
    }

    /// Add the sums, in f64, to `out` (one entry per source).
    fn add_to(&self, out: &mut [[f64; 4]]) {
        for (k, o) in out.iter_mut().enumerate() {
            for (a, v) in o.iter_mut().zip(&self.s) {
                *a += v[k] as f64;
            }
        }
    }
}

/// The kernel of the pair sums: the AVX2 + FMA one where the CPU has it (AVX-512 CPUs take it
/// too), else the portable one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernel {
    /// A square root and a division per pair, in any instruction set.
    Portable,
    /// Eight f32 lanes with the hardware inverse square root refined by a Newton step.
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Kernel {
    /// The fastest kernel this CPU runs, chosen by `talus_core::simd::level` (so `TALUS_SIMD`
    /// caps it as it caps every lane loop).
    fn for_cpu() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            use talus_core::simd::{Level, level};
            if level() >= Level::Avx2 {
                return Kernel::Avx2;
            }
        }
        Kernel::Portable
    }
}

/// The near sums of two distinct cells, grains `a` and `b` of `grains`: every grain of one
/// against every grain of the other, each pair once, added to `out_a` (one entry per grain
/// of a) and `out_b`. Softening ε² = `eps2`; grains at the same point are skipped.
fn add_pair_sums(
    kernel: Kernel,
    grains: &Grains,
    cells: [Range<usize>; 2],
    eps2: f32,
    scratch: &mut SourceSums,
    out: [&mut [[f64; 4]]; 2],
) {
    let [a, b] = cells;
    let [out_a, out_b] = out;
    assert!(a.len() == out_a.len() && b.len() == out_b.len());
    scratch.reset(b.len());
    let pass = Pass {
        sinks: a,
        sources: b,
        triangle: false,
        eps2,
    };
    run(kernel, grains, pass, scratch, out_a);
    scratch.add_to(out_b);
}

/// The near sums of one cell with itself, grains `cell` of `grains`: every pair within it once,
/// added to `out` (one entry per grain of the cell).
fn add_cell_sums(
    kernel: Kernel,
    grains: &Grains,
    cell: Range<usize>,
    eps2: f32,
    scratch: &mut SourceSums,
    out: &mut [[f64; 4]],
) {
    assert!(cell.len() == out.len());
    scratch.reset(cell.len());
    let pass = Pass {
        sinks: cell.clone(),
        sources: cell,
        triangle: true,
        eps2,
    };
    run(kernel, grains, pass, scratch, out);
    scratch.add_to(out);
}

/// The sums of every pair of grain stretches in `pairs` (`[a, a]`: a stretch with itself),
/// each pair of grains once, the pairs in parallel, each into its own slab: pair p's sums are
/// `slabs[offsets[p]..offsets[p + 1]]`, a's grains, then b's for a ≠ b. Each slab is computed
/// in one fixed order, so the result does not depend on the number of threads.
pub(super) fn pair_slabs(
    grains: &Grains,
    pairs: &[[Range<usize>; 2]],
    eps2: f32,
) -> (Vec<[f64; 4]>, Vec<usize>) {
    let mut offsets = Vec::with_capacity(pairs.len() + 1);
    offsets.push(0);
    for [a, b] in pairs {
        let size = a.len() + if a == b { 0 } else { b.len() };
        offsets.push(offsets[offsets.len() - 1] + size);
    }
    let mut slabs = vec![[0.0; 4]; offsets[pairs.len()]];
    let mut rest = &mut slabs[..];
    let mut parts = Vec::with_capacity(pairs.len());
    for w in offsets.windows(2) {
        let (mine, after) = std::mem::take(&mut rest).split_at_mut(w[1] - w[0]);
        parts.push(mine);
        rest = after;
    }
    let kernel = Kernel::for_cpu();
    pairs
        .par_iter()
        .zip(parts)
        .for_each_init(SourceSums::default, |scratch, ([a, b], slab)| {
            if a == b {
                add_cell_sums(kernel, grains, a.clone(), eps2, scratch, slab);
            } else {
                let (sa, sb) = slab.split_at_mut(a.len());
                let cells = [a.clone(), b.clone()];
                add_pair_sums(kernel, grains, cells, eps2, scratch, [sa, sb]);
            }
        });
    (slabs, offsets)
}

/// One pass of sinks over sources: every sink i of `sinks` against the sources of `sources`
/// (only those after i when `triangle`, for a cell with itself).
#[derive(Debug, Clone)]
struct Pass {
    sinks: Range<usize>,
    sources: Range<usize>,
    triangle: bool,
    eps2: f32,
}

/// `pass` by `kernel`: adds each sink's sums to `out` (one entry per sink) and the sources'
/// to `acc` (source j at `j − pass.sources.start`).
fn run(kernel: Kernel, g: &Grains, pass: Pass, acc: &mut SourceSums, out: &mut [[f64; 4]]) {
    let n = g.len();
    let padded = n + LANES;
    assert!(g.x.len() == padded && g.y.len() == padded && g.z.len() == padded);
    assert!(g.m.len() == padded);
    assert!(pass.sinks.end <= n && pass.sources.end <= n && out.len() == pass.sinks.len());
    assert!(acc.s.iter().all(|v| v.len() >= pass.sources.len() + LANES));
    match kernel {
        Kernel::Portable => run_portable(g, pass, acc, out),
        // SAFETY: `Kernel::Avx2` is chosen only when the CPU has AVX2 and FMA (`for_cpu`, or
        // the tests' own detection); the ranges and the padding were checked just above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { avx2::run(g, pass, acc, out) },
    }
}

/// The portable kernel: a square root and a division per pair, each sink's sums in
/// [`LANES`] f32 lanes reduced in f64 in lane order.
fn run_portable(g: &Grains, pass: Pass, acc: &mut SourceSums, out: &mut [[f64; 4]]) {
    let base = pass.sources.start;
    for (i, o) in pass.sinks.clone().zip(out.iter_mut()) {
        let (xi, yi, zi, mi) = (g.x[i], g.y[i], g.z[i], g.m[i]);
        let from = if pass.triangle { i + 1 } else { base };
        let mut lanes = [[0.0f32; LANES]; 4];
        for (l, j) in (from..pass.sources.end).enumerate() {
            let (dx, dy, dz) = (g.x[j] - xi, g.y[j] - yi, g.z[j] - zi);
            let d2 = dx * dx + dy * dy + dz * dz;
            if d2 > 0.0 {
                let inv = 1.0 / (d2 + pass.eps2).max(f32::MIN_POSITIVE).sqrt();
                let q = inv * inv * inv;
                let (qj, qi) = (q * g.m[j], q * mi);
                let k = l % LANES;
                lanes[0][k] += dx * qj;
                lanes[1][k] += dy * qj;
                lanes[2][k] += dz * qj;
                lanes[3][k] += inv * g.m[j];
                let s = j - base;
                acc.s[0][s] -= dx * qi;
                acc.s[1][s] -= dy * qi;
                acc.s[2][s] -= dz * qi;
                acc.s[3][s] += inv * mi;
            }
        }
        add(o, lanes.map(|v| v.iter().map(|&x| x as f64).sum()));
    }
}

fn add(o: &mut [f64; 4], s: [f64; 4]) {
    for (a, b) in o.iter_mut().zip(s) {
        *a += b;
    }
}

/// Lanes of the sink's sums (the width of an AVX2 register of f32).
const LANES: usize = 8;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Grains, LANES, Pass, SourceSums, add};
    use std::arch::x86_64::*;

    /// See [`super::run`]. 1/r from the hardware estimate (`vrsqrtps`, relative error below
    /// 1.5·2⁻¹²) refined by one Newton step y ← y (3/2 − r² y²/2), which leaves a relative
    /// error of about 1e-7. A sink's last vector of sources is read whole (the buffer is
    /// padded) with the lanes past the end switched off, and those lanes' sums go to the
    /// padding of the sources' sums (masked loads and stores are slow on some CPUs).
    /// (Two sinks per sweep, sharing the loads and stores of the sources' sums, measured no
    /// faster: their sums no longer fit the sixteen registers.)
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; the sinks and sources must lie within `g` (whose
    /// arrays carry `LANES` entries of padding), `out` must hold one entry per sink and every
    /// array of `acc` `sources.len() + LANES` entries.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn run(g: &Grains, pass: Pass, acc: &mut SourceSums, out: &mut [[f64; 4]]) {
        let k = Constants::new(pass.eps2);
        let src = [g.x.as_ptr(), g.y.as_ptr(), g.z.as_ptr(), g.m.as_ptr()];
        let base = pass.sources.start;
        let sums = acc.s.each_mut().map(|v| v.as_mut_ptr());
        for (i, o) in pass.sinks.clone().zip(out.iter_mut()) {
            let from = if pass.triangle { i + 1 } else { base };
            let mut sink = Sink::at(g, i);
            // SAFETY: the caller's contract (ranges within g and acc, padding).
            unsafe { sweep(&k, src, sums, from..pass.sources.end, base, &mut sink) };
            add(o, reduce(sink.sums));
        }
    }

    /// The constants of the kernel, in registers.
    struct Constants {
        soft: __m256,
        tiny: __m256,
        half: __m256,
        three_halves: __m256,
        zero: __m256,
        iota: __m256i,
        all: __m256,
    }

    impl Constants {
        #[target_feature(enable = "avx2,fma")]
        fn new(eps2: f32) -> Self {
            Constants {
                soft: _mm256_set1_ps(eps2),
                tiny: _mm256_set1_ps(f32::MIN_POSITIVE),
                half: _mm256_set1_ps(0.5),
                three_halves: _mm256_set1_ps(1.5),
                zero: _mm256_setzero_ps(),
                iota: _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
                all: _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
            }
        }
    }

    /// One sink: its position and mass broadcast, and its four sums in lanes.
    #[derive(Clone, Copy)]
    struct Sink {
        at: [__m256; 4],
        sums: [__m256; 4],
    }

    impl Sink {
        #[target_feature(enable = "avx2,fma")]
        fn at(g: &Grains, i: usize) -> Self {
            Sink {
                at: [g.x[i], g.y[i], g.z[i], g.m[i]].map(|v| _mm256_set1_ps(v)),
                sums: [_mm256_setzero_ps(); 4],
            }
        }
    }

    /// The sink against the sources `from` (their sums in `sums`, source j at `j − base`), a
    /// vector of sources at a time.
    ///
    /// # Safety
    /// As [`run`].
    #[target_feature(enable = "avx2,fma")]
    unsafe fn sweep(
        k: &Constants,
        src: [*const f32; 4],
        sums: [*mut f32; 4],
        from: std::ops::Range<usize>,
        base: usize,
        sink: &mut Sink,
    ) {
        let mut j = from.start;
        while j < from.end {
            // SAFETY: j < from.end <= g.len(), and g carries LANES entries of padding; the
            // sources' sums hold from.end − base + LANES entries.
            unsafe {
                let p = src.map(|a| _mm256_loadu_ps(a.add(j)));
                let mut live = k.all;
                if j + LANES > from.end {
                    // the lanes past the end (padding, or the next cell's grains) count for
                    // nothing, however close they are
                    let count = _mm256_set1_epi32((from.end - j) as i32);
                    live = _mm256_castsi256_ps(_mm256_cmpgt_epi32(count, k.iota));
                }
                let s = sums.map(|a| _mm256_loadu_ps(a.add(j - base)));
                let s = pair(k, p, live, sink, s);
                for (a, v) in sums.iter().zip(s) {
                    _mm256_storeu_ps(a.add(j - base), v);
                }
            }
            j += LANES;
        }
    }

    /// One sink against one vector of sources `p` (x, y, z, m), the lanes off in `live` left
    /// out: the sink's sums gain, the sources' sums `s` are returned updated.
    #[target_feature(enable = "avx2,fma")]
    fn pair(
        k: &Constants,
        p: [__m256; 4],
        live: __m256,
        sink: &mut Sink,
        s: [__m256; 4],
    ) -> [__m256; 4] {
        let [xi, yi, zi, mi] = sink.at;
        let dx = _mm256_sub_ps(p[0], xi);
        let dy = _mm256_sub_ps(p[1], yi);
        let dz = _mm256_sub_ps(p[2], zi);
        let d2 = _mm256_fmadd_ps(dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)));
        let r2 = _mm256_max_ps(_mm256_add_ps(d2, k.soft), k.tiny);
        let y = _mm256_rsqrt_ps(r2);
        let t = _mm256_fnmadd_ps(
            _mm256_mul_ps(k.half, r2),
            _mm256_mul_ps(y, y),
            k.three_halves,
        );
        // grains at the same point contribute nothing
        let apart = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(d2, k.zero), live);
        let inv = _mm256_and_ps(apart, _mm256_mul_ps(y, t));
        let q = _mm256_mul_ps(_mm256_mul_ps(inv, inv), inv);
        let qj = _mm256_mul_ps(q, p[3]);
        let a = &mut sink.sums;
        a[0] = _mm256_fmadd_ps(dx, qj, a[0]);
        a[1] = _mm256_fmadd_ps(dy, qj, a[1]);
        a[2] = _mm256_fmadd_ps(dz, qj, a[2]);
        a[3] = _mm256_fmadd_ps(inv, p[3], a[3]);
        let qi = _mm256_mul_ps(q, mi);
        [
            _mm256_fnmadd_ps(dx, qi, s[0]),
            _mm256_fnmadd_ps(dy, qi, s[1]),
            _mm256_fnmadd_ps(dz, qi, s[2]),
            _mm256_fmadd_ps(inv, mi, s[3]),
        ]
    }

    /// The lanes of each of the four sums added in f64: the two halves of each vector, then
    /// the pairs within them, always in the same order.
    #[target_feature(enable = "avx2,fma")]
    fn reduce(v: [__m256; 4]) -> [f64; 4] {
        let wide = v.map(|x| {
            _mm256_add_pd(
                _mm256_cvtps_pd(_mm256_castps256_ps128(x)),
                _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(x)),
            )
        });
        // [a0+a1, b0+b1, a2+a3, b2+b3] and the same for c, d
        let ab = _mm256_hadd_pd(wide[0], wide[1]);
        let cd = _mm256_hadd_pd(wide[2], wide[3]);
        // [a0+a1, b0+b1, c0+c1, d0+d1] + [a2+a3, b2+b3, c2+c3, d2+d3]
        let low = _mm256_permute2f128_pd::<0x20>(ab, cd);
        let high = _mm256_permute2f128_pd::<0x31>(ab, cd);
        let mut out = [0.0; 4];
        // SAFETY: `out` holds four f64.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), _mm256_add_pd(low, high)) };
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sources(n: usize, shift: f64) -> Sources {
        let mut s = Sources::default();
        for k in 0..n {
            let f = k as f64 + shift;
            s.x.push(10.0 + (1.3 * f).sin());
            s.y.push(-5.0 + (0.7 * f).cos());
            s.z.push((2.9 * f).sin());
            s.m.push(1.0 + 0.1 * f);
        }
        s
    }

    /// The f64 sums of grain `i` over the grains `from` of `s`, skipping coincident ones.
    fn exact(s: &Sources, i: usize, from: Range<usize>, eps2: f64) -> [f64; 4] {
        let mut out = [0.0; 4];
        for j in from {
            let d = [s.x[j] - s.x[i], s.y[j] - s.y[i], s.z[j] - s.z[i]];
            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if d2 > 0.0 {
                let inv = 1.0 / (d2 + eps2).sqrt();
                let w = s.m[j] * inv * inv * inv;
                for a in 0..3 {
                    out[a] += d[a] * w;
                }
                out[3] += s.m[j] * inv;
            }
        }
        out
    }

    fn close(got: &[[f64; 4]], want: &[[f64; 4]], what: &str) {
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            let scale = w.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for a in 0..4 {
                assert!(
                    (g[a] - w[a]).abs() <= 1e-5 * scale,
                    "{what} {k} {a}: {} vs {}",
                    g[a],
                    w[a]
                );
            }
        }
    }

    /// Both sides of a pair of cells and a cell with itself match the f64 sums to f32
    /// precision, for every tail length, by every kernel this CPU runs.
    #[test]
    fn pair_and_cell_sums_match_double_precision() {
        for (na, nb) in [(1, 1), (3, 7), (5, 8), (9, 17), (16, 40), (0, 5)] {
            let mut s = sources(na, 0.0);
            let t = sources(nb, 0.37);
            for k in 0..nb {
                s.x.push(t.x[k]);
                s.y.push(t.y[k]);
                s.z.push(t.z[k]);
                s.m.push(t.m[k]);
            }
            let g = Grains::relative(&s, [10.0, -5.0, 0.0]);
            let (a, b) = (0..na, na..na + nb);
            for eps2 in [0.0, 1e-3] {
                let want_a: Vec<_> = a.clone().map(|i| exact(&s, i, b.clone(), eps2)).collect();
                let want_b: Vec<_> = b.clone().map(|j| exact(&s, j, a.clone(), eps2)).collect();
                let want_self: Vec<_> = b.clone().map(|j| exact(&s, j, b.clone(), eps2)).collect();
                for kernel in kernels() {
                    let mut scratch = SourceSums::default();
                    let (mut got_a, mut got_b) = (vec![[0.0; 4]; na], vec![[0.0; 4]; nb]);
                    let mut got_self = vec![[0.0; 4]; nb];
                    let out = [&mut got_a[..], &mut got_b[..]];
                    let (pair, e) = ([a.clone(), b.clone()], eps2 as f32);
                    add_pair_sums(kernel, &g, pair, e, &mut scratch, out);
                    add_cell_sums(kernel, &g, b.clone(), e, &mut scratch, &mut got_self);
                    let what = format!("{kernel:?} {na} {nb} {eps2}");
                    close(&got_a, &want_a, &what);
                    close(&got_b, &want_b, &what);
                    close(&got_self, &want_self, &what);
                }
            }
        }
    }

    /// Coincident grains are skipped, and the sums of a pair of cells balance: the mass-weighted
    /// pulls of each side on the other are equal and opposite.
    #[test]
    fn pair_sums_balance_and_skip_coincident_grains() {
        let mut s = sources(12, 0.0);
        s.x[5] = s.x[4];
        s.y[5] = s.y[4];
        s.z[5] = s.z[4];
        let g = Grains::relative(&s, [10.0, -5.0, 0.0]);
        for kernel in kernels() {
            let mut scratch = SourceSums::default();
            let mut out = vec![[0.0; 4]; 12];
            add_cell_sums(kernel, &g, 0..12, 0.0, &mut scratch, &mut out);
            assert!(out.iter().flatten().all(|v| v.is_finite()));
            close(
                &out[4..6],
                &[exact(&s, 4, 0..12, 0.0), exact(&s, 5, 0..12, 0.0)],
                "coincident",
            );
            let (mut a, mut b) = (vec![[0.0; 4]; 5], vec![[0.0; 4]; 7]);
            let out = [&mut a[..], &mut b[..]];
            add_pair_sums(kernel, &g, [0..5, 5..12], 0.0, &mut scratch, out);
            for axis in 0..3 {
                let pull = |o: &[[f64; 4]], first: usize| -> f64 {
                    o.iter()
                        .enumerate()
                        .map(|(k, v)| s.m[first + k] * v[axis])
                        .sum()
                };
                let (on_a, on_b) = (pull(&a, 0), pull(&b, 5));
                assert!(
                    (on_a + on_b).abs() <= 1e-5 * on_a.abs().max(1.0),
                    "{on_a} {on_b}"
                );
            }
        }
    }

    /// Every kernel this CPU runs.
    fn kernels() -> Vec<Kernel> {
        let mut all = vec![Kernel::Portable];
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            all.push(Kernel::Avx2);
        }
        all
    }
}
