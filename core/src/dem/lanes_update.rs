//! The per-grain kicks and drifts of the integrator, as lane loops (the force gather's end of a
//! step, and the opening drift of a run): the closing half kick, the next step's opening half
//! kick and drift, the periodic wrap and the Verlet-list drift check, over the flat
//! components (x0, y0, z0, x1, …) of a run of grains, eight grains (24 components) at a time
//! so that the compiler vectorises them.
//!
//! Every component gets exactly the IEEE operations of the per-grain arithmetic with
//! [`Boundary::wrap`] and [`Boundary::displacement`] (tested bit for bit): v += f·(h/m), ω += τ·(h/I), x += v·dt, the wrap by
//! `lo + (x − lo) mod L` for a component that left the box (rare: done afterwards, one
//! component at a time), and |d|² = (d_x² + d_y²) + d_z² for the drift check.

use super::boundary::Boundary;
use super::particles::Vec3;

/// Grains per group of the lane loops.
const GROUP: usize = 8;
/// Components per group.
const WIDTH: usize = 3 * GROUP;

/// The components of a slice of vectors, x0, y0, z0, x1, ….
#[inline]
pub(crate) fn flat(v: &[Vec3]) -> &[f64] {
    bytemuck::cast_slice(v)
}

/// [`flat`], for writing.
#[inline]
pub(crate) fn flat_mut(v: &mut [Vec3]) -> &mut [f64] {
    bytemuck::cast_slice_mut(v)
}

/// The periodic box per component of a group: whether the axis is periodic, `lo`, `hi`,
/// `len` = hi − lo and `half` = 0.5·len; an open axis has lo = −∞, hi = +∞, len = 0,
/// half = +∞ (the minimum-image test never fires).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Axes {
    periodic: [bool; WIDTH],
    lo: [f64; WIDTH],
    hi: [f64; WIDTH],
    len: [f64; WIDTH],
    half: [f64; WIDTH],
}

impl Axes {
    /// The pattern of `b`'s periodic axes, repeated over a group.
    pub(crate) fn of(b: &Boundary) -> Self {
        let mut a = Self {
            periodic: [false; WIDTH],
            lo: [f64::NEG_INFINITY; WIDTH],
            hi: [f64::INFINITY; WIDTH],
            len: [0.0; WIDTH],
            half: [f64::INFINITY; WIDTH],
        };
        for q in 0..WIDTH {
            if let Some([lo, hi]) = b.periodic[q % 3] {
                let l = hi - lo;
                (a.lo[q], a.hi[q], a.len[q], a.half[q]) = (lo, hi, l, 0.5 * l);
                a.periodic[q] = true;
            }
        }
        a
    }
}

/// The state of a run of grains at the start of the update (flat components).
pub(crate) struct Now<'a> {
    pub(crate) x: &'a [f64],
    pub(crate) v: &'a [f64],
    pub(crate) w: &'a [f64],
}

impl<'a> Now<'a> {
    /// The flat components of a run of grains' positions, velocities and spins.
    pub(crate) fn of(x: &'a [Vec3], v: &'a [Vec3], w: &'a [Vec3]) -> Self {
        Self {
            x: flat(x),
            v: flat(v),
            w: flat(w),
        }
    }
}

/// The next state of the same grains (flat components), written here.
pub(crate) struct Next<'a> {
    pub(crate) x: &'a mut [f64],
    pub(crate) v: &'a mut [f64],
    pub(crate) w: &'a mut [f64],
}

impl<'a> Next<'a> {
    /// [`Now::of`], for writing.
    pub(crate) fn of(x: &'a mut [Vec3], v: &'a mut [Vec3], w: &'a mut [Vec3]) -> Self {
        Self {
            x: flat_mut(x),
            v: flat_mut(v),
            w: flat_mut(w),
        }
    }
}

/// The forces on the grains and what they are integrated with (flat components).
pub(crate) struct Drive<'a> {
    /// Force and torque per component.
    pub(crate) f: &'a [f64],
    pub(crate) t: &'a [f64],
    /// h/m and h/I per component (the grain's value three times).
    pub(crate) kv: &'a [f64],
    pub(crate) kw: &'a [f64],
    /// Time step.
    pub(crate) dt: f64,
}

/// What the update found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Found {
    /// A grain moved farther than the limit from its reference position.
    pub(crate) far: bool,
    /// The first grain (index within the run) whose state at the start was not finite.
    pub(crate) non_finite: Option<usize>,
}

crate::lane_kernel! {
    /// Update a run of grains, `modes` = (kick, drift): with kick, the closing half kick;
    /// with drift, the next step's opening half kick and drift, the wrap, and the drift check
    /// against `reference` (flat positions at the last list build, with the squared limit;
    /// `None`: not checked). Compiled for the CPU's widest SIMD units (`run` is inlined here).
    pub(crate) fn update(
        now: Now<'_>,
        next: Next<'_>,
        drive: &Drive<'_>,
        modes: (bool, bool),
        axes: &Axes,
        reference: Option<(&[f64], f64)>,
    ) -> Found {
        match modes {
            (true, true) => run::<true, true>(now, next, drive, axes, reference),
            (true, false) => run::<true, false>(now, next, drive, axes, reference),
            (false, true) => run::<false, true>(now, next, drive, axes, reference),
            (false, false) => run::<false, false>(now, next, drive, axes, reference),
        }
    }
}

// (inlined into each SIMD copy of `update`)
#[inline(always)]
fn run<const KICK: bool, const DRIFT: bool>(
    now: Now<'_>,
    next: Next<'_>,
    d: &Drive<'_>,
    axes: &Axes,
    reference: Option<(&[f64], f64)>,
) -> Found {
    let len = now.x.len();
    assert!(
        len.is_multiple_of(3)
            && [
                now.v.len(),
                now.w.len(),
                next.x.len(),
                next.v.len(),
                next.w.len()
            ] == [len; 5]
            && [d.f.len(), d.t.len(), d.kv.len(), d.kw.len()] == [len; 4]
            && reference.is_none_or(|(r, _)| r.len() == len)
    );
    let mut found = Found {
        far: false,
        non_finite: None,
    };
    let mut start = 0;
    while start < len {
        let width = WIDTH.min(len - start);
        let r = start..start + width;
        let group = Group {
            x: &now.x[r.clone()],
            v: &now.v[r.clone()],
            w: &now.w[r.clone()],
            f: &d.f[r.clone()],
            t: &d.t[r.clone()],
            kv: &d.kv[r.clone()],
            kw: &d.kw[r.clone()],
        };
        let (xo, vo, wo) = (
            &mut next.x[r.clone()],
            &mut next.v[r.clone()],
            &mut next.w[r.clone()],
        );
        let reference = reference.map(|(p, limit)| (&p[r.clone()], limit));
        let g = if width == WIDTH {
            group_update::<KICK, DRIFT, WIDTH>(&group, (xo, vo, wo), d.dt, axes, reference)
        } else {
            group_update::<KICK, DRIFT, 3>(&group, (xo, vo, wo), d.dt, axes, reference)
        };
        found.far |= g.far;
        if found.non_finite.is_none() {
            found.non_finite = g.non_finite.map(|k| start / 3 + k);
        }
        start += if width == WIDTH { WIDTH } else { 3 };
    }
    found
}

/// The inputs of one group of components.
struct Group<'a> {
    x: &'a [f64],
    v: &'a [f64],
    w: &'a [f64],
    f: &'a [f64],
    t: &'a [f64],
    kv: &'a [f64],
    kw: &'a [f64],
}

/// One group of `N` components (`N` = [`WIDTH`], or 3 for a single grain at the end).
#[inline(always)]
fn group_update<const KICK: bool, const DRIFT: bool, const N: usize>(
    g: &Group<'_>,
    (xo, vo, wo): (&mut [f64], &mut [f64], &mut [f64]),
    dt: f64,
    axes: &Axes,
    reference: Option<(&[f64], f64)>,
) -> Found {
    let (x, v, w) = (&g.x[..N], &g.v[..N], &g.w[..N]);
    let (f, t, kv, kw) = (&g.f[..N], &g.t[..N], &g.kv[..N], &g.kw[..N]);
    let (xo, vo, wo) = (&mut xo[..N], &mut vo[..N], &mut wo[..N]);
    let mut bad = [false; N];
    let mut leaves = false;
    for q in 0..N {
        bad[q] = !(x[q].is_finite() & v[q].is_finite() & w[q].is_finite());
        let (mut xq, mut vq, mut wq) = (x[q], v[q], w[q]);
        if KICK {
            vq += f[q] * kv[q];
            wq += t[q] * kw[q];
        }
        if DRIFT {
            // the next step's opening kick (same forces, same factors) and drift
            vq += f[q] * kv[q];
            wq += t[q] * kw[q];
            xq += vq * dt;
            leaves |= axes.periodic[q] & ((xq < axes.lo[q]) | (xq >= axes.hi[q]));
        }
        (xo[q], vo[q], wo[q]) = (xq, vq, wq);
    }
    if DRIFT && leaves {
        // the few components that left the box, as Boundary::wrap does it
        for (q, xq) in xo.iter_mut().enumerate() {
            if axes.periodic[q] && (*xq < axes.lo[q] || *xq >= axes.hi[q]) {
                *xq = axes.lo[q] + (*xq - axes.lo[q]).rem_euclid(axes.len[q]);
            }
        }
    }
    let mut far = false;
    if let (true, Some((r, limit))) = (DRIFT, reference) {
        let r = &r[..N];
        let mut sq = [0.0; N];
        for q in 0..N {
            // minimum image, as Boundary::displacement
            let d = xo[q] - r[q];
            let d = if d > axes.half[q] {
                d - axes.len[q]
            } else if d < -axes.half[q] {
                d + axes.len[q]
            } else {
                d
            };
            sq[q] = d * d;
        }
        for s in sq.chunks_exact(3) {
            far |= (s[0] + s[1]) + s[2] > limit;
        }
    }
    Found {
        far,
        non_finite: bad.chunks_exact(3).position(|b| b.iter().any(|&x| x)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane loops against the per-grain arithmetic they replace, bit for bit, with grains
    /// leaving a periodic box on both sides and by more than one period, an open axis, a run
    /// length that is not a multiple of the group, and the drift check on both sides of the
    /// limit.
    #[test]
    fn lane_update_matches_the_per_grain_arithmetic() {
        let b = Boundary {
            periodic: [Some([0.0, 1.0]), None, Some([-2.0, 3.0])],
            walls: Vec::new(),
            strain_rate: None,
        };
        let axes = Axes::of(&b);
        let n = 29;
        let mut s: u64 = 7;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let v3 = |r: &mut dyn FnMut() -> f64, s: f64| Vec3::new(r() * s, r() * s, r() * s);
        let x: Vec<Vec3> = (0..n)
            .map(|_| {
                let p = v3(&mut rnd, 1.0);
                Vec3::new(p.x + 0.5, p.y * 10.0, p.z * 5.0 + 0.5)
            })
            .collect();
        let v: Vec<Vec3> = (0..n).map(|k| v3(&mut rnd, 4.0 * (k % 4) as f64)).collect();
        let w: Vec<Vec3> = (0..n).map(|_| v3(&mut rnd, 2.0)).collect();
        // every fourth grain is at rest and unforced: it stays within the list's limit
        let f: Vec<Vec3> = (0..n)
            .map(|k| v3(&mut rnd, if k % 4 == 0 { 0.0 } else { 3.0 }))
            .collect();
        let t: Vec<Vec3> = (0..n).map(|_| v3(&mut rnd, 3.0)).collect();
        let k: Vec<(f64, f64)> = (0..n).map(|_| (rnd() + 1.0, rnd() + 1.0)).collect();
        let reference: Vec<Vec3> = x.iter().map(|p| p + v3(&mut rnd, 0.2)).collect();
        let (kv, kw): (Vec<f64>, Vec<f64>) = k.iter().flat_map(|&(a, b)| [(a, b); 3]).unzip();
        let dt = 0.7;
        let limit = 0.3f64.powi(2);
        // the lane update of grains with velocities `vel`: the next state and what it found
        let lanes = |vel: &[Vec3], flags: (bool, bool), reference: Option<(&[f64], f64)>| {
            let (mut xo, mut vo, mut wo) = (x.clone(), v.clone(), w.clone());
            let found = update(
                Now {
                    x: flat(&x),
                    v: flat(vel),
                    w: flat(&w),
                },
                Next {
                    x: flat_mut(&mut xo),
                    v: flat_mut(&mut vo),
                    w: flat_mut(&mut wo),
                },
                &Drive {
                    f: flat(&f),
                    t: flat(&t),
                    kv: &kv,
                    kw: &kw,
                    dt,
                },
                flags,
                &axes,
                reference,
            );
            (xo, vo, wo, found)
        };
        for (kick, drift) in [(true, true), (true, false), (false, true), (false, false)] {
            let (xo, vo, wo, found) = lanes(&v, (kick, drift), Some((flat(&reference), limit)));
            let mut far_grains = 0;
            for g in 0..n {
                let (mut xg, mut vg, mut wg) = (x[g], v[g], w[g]);
                let (a, c) = k[g];
                if kick {
                    vg += f[g] * a;
                    wg += t[g] * c;
                }
                if drift {
                    vg += f[g] * a;
                    wg += t[g] * c;
                    xg += vg * dt;
                    b.wrap(&mut xg);
                    far_grains +=
                        usize::from(b.displacement(&reference[g], &xg).norm_squared() > limit);
                }
                for (got, want) in [(xo[g], xg), (vo[g], vg), (wo[g], wg)] {
                    for c in 0..3 {
                        assert_eq!(got[c].to_bits(), want[c].to_bits(), "grain {g}");
                    }
                }
            }
            // the drift check sees both kinds of grain here
            assert!(
                !drift || (0 < far_grains && far_grains < n),
                "{far_grains} of {n}"
            );
            assert_eq!(found.far, far_grains > 0);
            assert_eq!(found.non_finite, None);
        }
        // a non-finite grain is found, the first one of the run
        let mut bad = v.clone();
        bad[20].y = f64::NAN;
        bad[26].x = f64::INFINITY;
        let (_, _, _, found) = lanes(&bad, (true, true), None);
        assert_eq!(found.non_finite, Some(20));
        assert!(!found.far);
    }
}
