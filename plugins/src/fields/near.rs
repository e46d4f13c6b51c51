//! The near field of the fast multipole method: direct sums between nearby cells in single
//! precision, accumulated in double.
//!
//! The grains are copied once per evaluation as f32 coordinates measured from the root
//! cell's centre of mass, so that a difference x_j − x_i carries an absolute error of about
//! 1e-7 of the body's size whatever the absolute coordinates are (a relative error of about
//! 1e-5 on the closest pairs even at 10⁶ grains). A leaf's partners are gathered into one
//! buffer, and each sink grain sums m_j d_j / (r² + ε²)^{3/2} and m_j / (r² + ε²)^{1/2} over
//! it in f32 lanes (sixteen with AVX-512, eight with AVX2 + FMA, chosen at run time; a portable
//! loop otherwise), a block of sinks per load of sources; the lanes are reduced in f64 in a
//! fixed order. The force error this adds (about 1e-6 relative, measured in the tests of
//! `fmm`) is far below the expansions' 1e-3, and the result depends only on the buffer's
//! order, never on the number of threads.

use super::direct::Sources;

/// SIMD width of the single-precision near sums (sixteen f32 lanes fill an AVX-512 register).
const LANES: usize = 16;

/// Sinks summed together against each load of sources (register blocking).
const BLOCK: usize = 4;

/// Single-precision sources: f32 coordinates relative to an origin, and masses.
#[derive(Debug, Default, Clone)]
pub(super) struct NearBuffer {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    m: Vec<f32>,
}

impl NearBuffer {
    /// Every source of `src`, measured from `origin`.
    pub(super) fn relative(src: &Sources, origin: [f64; 3]) -> Self {
        let rel = |v: &[f64], o: f64| v.iter().map(|&c| (c - o) as f32).collect();
        NearBuffer {
            x: rel(&src.x, origin[0]),
            y: rel(&src.y, origin[1]),
            z: rel(&src.z, origin[2]),
            m: src.m.iter().map(|&m| m as f32).collect(),
        }
    }

    /// Empty the buffer, keeping the capacity.
    pub(super) fn clear(&mut self) {
        for v in [&mut self.x, &mut self.y, &mut self.z, &mut self.m] {
            v.clear();
        }
    }

    /// Append the sources `range` of `other`.
    pub(super) fn extend(&mut self, other: &NearBuffer, range: std::ops::Range<usize>) {
        self.x.extend_from_slice(&other.x[range.clone()]);
        self.y.extend_from_slice(&other.y[range.clone()]);
        self.z.extend_from_slice(&other.z[range.clone()]);
        self.m.extend_from_slice(&other.m[range]);
    }

    fn len(&self) -> usize {
        self.x.len()
    }

    fn at(&self, k: usize) -> [f32; 3] {
        [self.x[k], self.y[k], self.z[k]]
    }
}

/// For the sinks `sinks` (a range of `grains`, measured from the same origin as `buf`), the sums
/// [Σ m d_x / r³, Σ m d_y / r³, Σ m d_z / r³, Σ m / r] over the sources of `buf` (softened by
/// ε², d = x_source − x_sink, a source at the sink itself skipped), added to `out`.
pub(super) fn add_near_sums(
    buf: &NearBuffer,
    grains: &NearBuffer,
    sinks: std::ops::Range<usize>,
    eps2: f32,
    out: &mut [[f64; 4]],
) {
    assert_eq!(sinks.len(), out.len());
    let first = sinks.start;
    for (b, sums) in out.chunks_mut(BLOCK).enumerate() {
        let start = first + b * BLOCK;
        let padded: [[f32; 3]; BLOCK] =
            std::array::from_fn(|k| grains.at(if k < sums.len() { start + k } else { start }));
        let got = block_sums(buf, &padded, sums.len(), eps2);
        for (o, g) in sums.iter_mut().zip(got) {
            for (a, b) in o.iter_mut().zip(g) {
                *a += b;
            }
        }
    }
}

/// The sums of [`add_near_sums`] for one block of sinks: the AVX-512 kernel where the CPU has
/// it, else the AVX2 + FMA one, else the portable one (chosen at run time by
/// `talus_core::simd::level`, so a binary built for any x86-64 takes the fast path of the CPU
/// it runs on, and `TALUS_SIMD` caps it as it caps every lane loop).
///
/// Only the first `count` sinks need their sums (the rest pad the block); the AVX2 kernel
/// skips the padding, the others compute it and it is discarded.
fn block_sums(
    buf: &NearBuffer,
    sinks: &[[f32; 3]; BLOCK],
    count: usize,
    eps2: f32,
) -> [[f64; 4]; BLOCK] {
    #[cfg(target_arch = "x86_64")]
    {
        use talus_core::simd::{Level, level};
        match level() {
            // SAFETY: `level` reports AVX-512 only when the CPU has AVX-512F (and VL, DQ, BW).
            Level::Avx512 => return unsafe { avx512::block_sums(buf, sinks, eps2) },
            // SAFETY: `level` reports AVX2 only when the CPU has AVX2 and FMA.
            Level::Avx2 => return unsafe { avx2::block_sums(buf, sinks, count, eps2) },
            Level::Base => {}
        }
    }
    block_sums_portable(buf, sinks, eps2)
}

/// The portable block kernel: f32 lanes with a square root and a division per pair.
// the lane index addresses the sources and the accumulators alike
#[allow(clippy::needless_range_loop)]
fn block_sums_portable(
    buf: &NearBuffer,
    sinks: &[[f32; 3]; BLOCK],
    eps2: f32,
) -> [[f64; 4]; BLOCK] {
    let n = buf.len();
    let mut acc = [[[0.0f32; LANES]; 4]; BLOCK];
    let mut c = 0;
    while c < n {
        let width = LANES.min(n - c);
        for (s, sink) in sinks.iter().enumerate() {
            for l in 0..width {
                let j = c + l;
                let (dx, dy, dz) = (buf.x[j] - sink[0], buf.y[j] - sink[1], buf.z[j] - sink[2]);
                let d2 = dx * dx + dy * dy + dz * dz;
                if d2 > 0.0 {
                    let inv = 1.0 / (d2 + eps2).sqrt();
                    let um = inv * buf.m[j];
                    let w = inv * inv * um;
                    acc[s][0][l] += dx * w;
                    acc[s][1][l] += dy * w;
                    acc[s][2][l] += dz * w;
                    acc[s][3][l] += um;
                }
            }
        }
        c += LANES;
    }
    acc.map(|sums| sums.map(|lanes| lanes.iter().map(|&v| v as f64).sum()))
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{BLOCK, LANES, NearBuffer};
    use std::arch::x86_64::*;

    /// See [`super::block_sums`]: 1/r from the hardware estimate (`vrsqrt14ps`, relative
    /// error below 2⁻¹⁴) refined by one Newton step y ← y (3/2 − r² y²/2), which leaves
    /// about one unit in the last place of f32; sixteen sources per step, the tail by masked
    /// loads, and the lanes reduced in f64 in lane order.
    ///
    /// # Safety
    /// The CPU must support AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn block_sums(
        buf: &NearBuffer,
        sinks: &[[f32; 3]; BLOCK],
        eps2: f32,
    ) -> [[f64; 4]; BLOCK] {
        let n = buf.len();
        assert!(buf.y.len() == n && buf.z.len() == n && buf.m.len() == n);
        let soft = _mm512_set1_ps(eps2);
        let tiny = _mm512_set1_ps(f32::MIN_POSITIVE);
        let (half, three_halves) = (_mm512_set1_ps(0.5), _mm512_set1_ps(1.5));
        let zero = _mm512_setzero_ps();
        let at = sinks.map(|s| s.map(|v| _mm512_set1_ps(v)));
        let mut acc = [[zero; 4]; BLOCK];
        let mut c = 0;
        while c < n {
            let lanes: __mmask16 = if n - c >= LANES {
                0xffff
            } else {
                (1u16 << (n - c)) - 1
            };
            // SAFETY: the mask covers only indices c..n of slices of length n.
            let (px, py, pz, pm) = unsafe {
                (
                    _mm512_maskz_loadu_ps(lanes, buf.x.as_ptr().add(c)),
                    _mm512_maskz_loadu_ps(lanes, buf.y.as_ptr().add(c)),
                    _mm512_maskz_loadu_ps(lanes, buf.z.as_ptr().add(c)),
                    _mm512_maskz_loadu_ps(lanes, buf.m.as_ptr().add(c)),
                )
            };
            for (sink, a) in at.iter().zip(acc.iter_mut()) {
                let dx = _mm512_sub_ps(px, sink[0]);
                let dy = _mm512_sub_ps(py, sink[1]);
                let dz = _mm512_sub_ps(pz, sink[2]);
                let d2 = _mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dx, dx)));
                let r2 = _mm512_max_ps(_mm512_add_ps(d2, soft), tiny);
                let y = _mm512_rsqrt14_ps(r2);
                let t =
                    _mm512_fnmadd_ps(_mm512_mul_ps(half, r2), _mm512_mul_ps(y, y), three_halves);
                // a source at the sink itself (and the masked tail) contributes nothing
                let apart = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(d2, zero) & lanes;
                let inv = _mm512_maskz_mul_ps(apart, y, t);
                let um = _mm512_mul_ps(inv, pm);
                let w = _mm512_mul_ps(_mm512_mul_ps(inv, inv), um);
                a[0] = _mm512_fmadd_ps(dx, w, a[0]);
                a[1] = _mm512_fmadd_ps(dy, w, a[1]);
                a[2] = _mm512_fmadd_ps(dz, w, a[2]);
                a[3] = _mm512_add_ps(a[3], um);
            }
            c += LANES;
        }
        acc.map(|sums| sums.map(|v| reduce(v)))
    }

    /// The sixteen lanes summed in f64, in lane order.
    #[target_feature(enable = "avx512f")]
    fn reduce(v: __m512) -> f64 {
        let mut lanes = [0.0f32; LANES];
        // SAFETY: `lanes` holds sixteen f32.
        unsafe { _mm512_storeu_ps(lanes.as_mut_ptr(), v) };
        lanes.iter().map(|&x| x as f64).sum()
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{BLOCK, NearBuffer};
    use std::arch::x86_64::*;

    /// Eight f32 lanes per AVX2 register.
    const WIDTH: usize = 8;

    /// Sinks per pass over the sources.
    const GROUP: usize = 2;

    /// See [`super::block_sums`]: as the AVX-512 kernel, in eight lanes. 1/r from the hardware
    /// estimate (`vrsqrtps`, relative error below 1.5·2⁻¹²) refined by one Newton step, which
    /// leaves a relative error of about 1e-7; the sinks go two at a time over the sources, so
    /// that the accumulators, the sources and the temporaries fit the sixteen registers; the
    /// tail by masked loads; the lanes reduced in f64 in lane order.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn block_sums(
        buf: &NearBuffer,
        sinks: &[[f32; 3]; BLOCK],
        count: usize,
        eps2: f32,
    ) -> [[f64; 4]; BLOCK] {
        let mut out = [[0.0; 4]; BLOCK];
        let used = count.clamp(1, BLOCK);
        for (group, sums) in sinks[..used].chunks(GROUP).zip(out.chunks_mut(GROUP)) {
            let got = group_sums::<GROUP>(
                buf,
                std::array::from_fn(|k| group[k.min(group.len() - 1)]),
                eps2,
            );
            for (o, g) in sums.iter_mut().zip(got) {
                *o = g;
            }
        }
        out
    }

    /// The four sums of two sinks over every source of `buf`.
    #[target_feature(enable = "avx2,fma")]
    fn group_sums<const S: usize>(
        buf: &NearBuffer,
        sinks: [[f32; 3]; S],
        eps2: f32,
    ) -> [[f64; 4]; S] {
        let n = buf.len();
        assert!(buf.y.len() == n && buf.z.len() == n && buf.m.len() == n);
        let soft = _mm256_set1_ps(eps2);
        let tiny = _mm256_set1_ps(f32::MIN_POSITIVE);
        let (half, three_halves) = (_mm256_set1_ps(0.5), _mm256_set1_ps(1.5));
        let zero = _mm256_setzero_ps();
        let at = sinks.map(|s| s.map(|v| _mm256_set1_ps(v)));
        let mut acc = [[zero; 4]; S];
        let mut add = |px: __m256, py: __m256, pz: __m256, pm: __m256| {
            for (sink, a) in at.iter().zip(acc.iter_mut()) {
                let dx = _mm256_sub_ps(px, sink[0]);
                let dy = _mm256_sub_ps(py, sink[1]);
                let dz = _mm256_sub_ps(pz, sink[2]);
                let d2 = _mm256_fmadd_ps(dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)));
                let r2 = _mm256_max_ps(_mm256_add_ps(d2, soft), tiny);
                let y = _mm256_rsqrt_ps(r2);
                let t =
                    _mm256_fnmadd_ps(_mm256_mul_ps(half, r2), _mm256_mul_ps(y, y), three_halves);
                // a source at the sink itself contributes nothing (the masked tail has zero
                // mass and zero offset, so it adds nothing either)
                let apart = _mm256_cmp_ps::<_CMP_GT_OQ>(d2, zero);
                let inv = _mm256_and_ps(apart, _mm256_mul_ps(y, t));
                let um = _mm256_mul_ps(inv, pm);
                let w = _mm256_mul_ps(_mm256_mul_ps(inv, inv), um);
                a[0] = _mm256_fmadd_ps(dx, w, a[0]);
                a[1] = _mm256_fmadd_ps(dy, w, a[1]);
                a[2] = _mm256_fmadd_ps(dz, w, a[2]);
                a[3] = _mm256_add_ps(a[3], um);
            }
        };
        let whole = n - n % WIDTH;
        for c in (0..whole).step_by(WIDTH) {
            // SAFETY: c + WIDTH <= n, the length of all four slices.
            unsafe {
                add(
                    _mm256_loadu_ps(buf.x.as_ptr().add(c)),
                    _mm256_loadu_ps(buf.y.as_ptr().add(c)),
                    _mm256_loadu_ps(buf.z.as_ptr().add(c)),
                    _mm256_loadu_ps(buf.m.as_ptr().add(c)),
                )
            };
        }
        if whole < n {
            let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            let lanes = _mm256_cmpgt_epi32(_mm256_set1_epi32((n - whole) as i32), iota);
            // SAFETY: the mask covers only indices whole..n of slices of length n (masked-off
            // lanes are neither read nor faulted).
            unsafe {
                add(
                    _mm256_maskload_ps(buf.x.as_ptr().add(whole), lanes),
                    _mm256_maskload_ps(buf.y.as_ptr().add(whole), lanes),
                    _mm256_maskload_ps(buf.z.as_ptr().add(whole), lanes),
                    _mm256_maskload_ps(buf.m.as_ptr().add(whole), lanes),
                )
            };
        }
        acc.map(|sums| sums.map(|v| reduce(v)))
    }

    /// The eight lanes summed in f64, in lane order.
    #[target_feature(enable = "avx2,fma")]
    fn reduce(v: __m256) -> f64 {
        let mut lanes = [0.0f32; WIDTH];
        // SAFETY: `lanes` holds eight f32.
        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), v) };
        lanes.iter().map(|&x| x as f64).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn buffer(n: usize) -> (Sources, NearBuffer) {
        let mut s = Sources::default();
        for k in 0..n {
            let f = k as f64;
            s.x.push(10.0 + (1.3 * f).sin());
            s.y.push(-5.0 + (0.7 * f).cos());
            s.z.push((2.9 * f).sin());
            s.m.push(1.0 + 0.1 * f);
        }
        let b = NearBuffer::relative(&s, [10.0, -5.0, 0.0]);
        (s, b)
    }

    /// The f64 sums of one sink over `s`, skipping the sink itself.
    fn exact(s: &Sources, x: [f64; 3], eps2: f64) -> [f64; 4] {
        let mut out = [0.0; 4];
        for j in 0..s.x.len() {
            let d = [s.x[j] - x[0], s.y[j] - x[1], s.z[j] - x[2]];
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

    /// The first sink's sums by every vector kernel this CPU can run.
    fn vector_kernels(b: &NearBuffer, sink: [f32; 3], eps2: f32) -> Vec<[f64; 4]> {
        let mut got = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            let block = [sink; BLOCK];
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: checked just above.
                got.push(unsafe { avx512::block_sums(b, &block, eps2) }[0]);
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: checked just above.
                got.push(unsafe { avx2::block_sums(b, &block, 1, eps2) }[0]);
            }
        }
        got
    }

    /// Every kernel matches the f64 sums to f32 precision for every tail length and block fill,
    /// skip the sink itself, and agree with each other.
    #[test]
    fn near_kernels_match_double_precision_sums() {
        for n in [0, 1, 7, 15, 16, 17, 40] {
            let (s, b) = buffer(n);
            // sinks: the first grains of the buffer itself, then points off it
            let mut at: Vec<[f64; 3]> = (0..n.min(3)).map(|k| [s.x[k], s.y[k], s.z[k]]).collect();
            at.extend((0..3).map(|k| [10.3, -4.9, 0.2 * k as f64]));
            let mut pts = Sources::default();
            for x in &at {
                pts.x.push(x[0]);
                pts.y.push(x[1]);
                pts.z.push(x[2]);
                pts.m.push(0.0);
            }
            let grains = NearBuffer::relative(&pts, [10.0, -5.0, 0.0]);
            for sinks in 1..=at.len() {
                for eps2 in [0.0, 1e-3] {
                    let mut got = vec![[0.0; 4]; sinks];
                    add_near_sums(&b, &grains, 0..sinks, eps2 as f32, &mut got);
                    for (k, g) in got.iter().enumerate() {
                        let want = exact(&s, at[k], eps2);
                        let slow = block_sums_portable(&b, &[grains.at(k); BLOCK], eps2 as f32)[0];
                        let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                        for a in 0..4 {
                            assert!(
                                (g[a] - want[a]).abs() <= 1e-5 * scale,
                                "{n} {k} {a}: {} vs {}",
                                g[a],
                                want[a]
                            );
                            assert!((g[a] - slow[a]).abs() <= 1e-5 * scale);
                            for fast in vector_kernels(&b, grains.at(k), eps2 as f32) {
                                assert!((fast[a] - want[a]).abs() <= 1e-5 * scale);
                            }
                        }
                    }
                }
            }
        }
    }
}
