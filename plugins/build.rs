//! Generates the straight-line Cartesian expansion kernels (M2L and the derivatives of 1/r)
//! of orders 1 to MAX_ORDER into `$OUT_DIR/cartesian_kernels.rs`. Written out term by term,
//! with every index a constant, they run several times faster than the table-driven loops of
//! `fields::cartesian`, which remain for higher orders and as the reference in tests.

use std::fmt::Write as _;

include!("src/fields/multi_index.rs");

const MAX_ORDER: usize = 8;
/// Highest order of the eight-lane kernels: their straight-line bodies grow as p⁶, and at
/// orders 5-6 they add minutes to the build (higher orders run the scalar table loop).
const MAX_LANE_ORDER: usize = 4;

fn factorial(n: usize) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

/// The M2L kernel of `order`: L_A[k] += Σ_n (−1)^|n| M_B[n] D[n+k] and
/// L_B[k] += (−1)^|k| Σ_n M_A[n] D[n+k].
fn m2l(order: usize, out: &mut String) {
    let terms = multi_indices(order);
    let len = terms.len();
    writeln!(
        out,
        "/// Mutual M2L of order {order} ({len} terms), written out."
    )
    .unwrap();
    writeln!(out, "#[allow(clippy::all)]\npub fn m2l_{order}(d: &[f64], ma: &[f64], la: &mut [f64], mb: &[f64], lb: &mut [f64]) {{").unwrap();
    writeln!(out, "    let d: &[f64; {len}] = d.try_into().unwrap();").unwrap();
    for name in ["ma", "mb"] {
        writeln!(
            out,
            "    let {name}: &[f64; {len}] = {name}.try_into().unwrap();"
        )
        .unwrap();
    }
    for name in ["la", "lb"] {
        writeln!(
            out,
            "    let {name}: &mut [f64; {len}] = {name}.try_into().unwrap();"
        )
        .unwrap();
    }
    for (k, nk) in terms.iter().enumerate() {
        let (mut a_terms, mut b_terms) = (String::new(), String::new());
        for (n, nn) in terms.iter().enumerate() {
            let sum = [nk[0] + nn[0], nk[1] + nn[1], nk[2] + nn[2]];
            if sum.iter().sum::<usize>() > order {
                continue;
            }
            let s = term_position(sum);
            let sign = if (nn[0] + nn[1] + nn[2]) % 2 == 0 {
                '+'
            } else {
                '-'
            };
            write!(a_terms, " {sign} mb[{n}] * d[{s}]").unwrap();
            write!(b_terms, " + ma[{n}] * d[{s}]").unwrap();
        }
        let k_sign = if (nk[0] + nk[1] + nk[2]) % 2 == 0 {
            ""
        } else {
            "-"
        };
        writeln!(out, "    la[{k}] += 0.0{a_terms};").unwrap();
        if k_sign.is_empty() {
            writeln!(out, "    lb[{k}] += 0.0{b_terms};").unwrap();
        } else {
            writeln!(out, "    lb[{k}] -= 0.0{b_terms};").unwrap();
        }
    }
    writeln!(out, "}}\n").unwrap();
}

/// The derivatives D_n(R) = ∂^n (1/|R|) of `order` by the Taylor-coefficient recurrence.
/// The derivatives D_n(R) = ∂^n (1/|R|) of `order` by the Taylor-coefficient recurrence,
/// generic over the lane type (f64, or eight f64 lanes).
fn derivatives(order: usize, out: &mut String) {
    let terms = multi_indices(order);
    let len = terms.len();
    let mut body = String::new();
    writeln!(
        body,
        "    let out: &mut [T; {len}] = out.try_into().unwrap();"
    )
    .unwrap();
    writeln!(
        body,
        "    let inv_r2 = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).recip();"
    )
    .unwrap();
    writeln!(body, "    let t0 = inv_r2.sqrt();").unwrap();
    for (k, n) in terms.iter().enumerate().skip(1) {
        let degree = (n[0] + n[1] + n[2]) as f64;
        let (mut first, mut second) = (Vec::new(), Vec::new());
        for axis in 0..3 {
            let mut m = *n;
            if n[axis] >= 1 {
                m[axis] -= 1;
                first.push(format!("r[{axis}] * t{}", term_position(m)));
            }
            if n[axis] >= 2 {
                m[axis] -= 1;
                second.push(format!("t{}", term_position(m)));
            }
        }
        let c1 = -(2.0 * degree - 1.0) / degree;
        let c2 = -(degree - 1.0) / degree;
        let mut e = format!("T::splat({c1:?}) * ({})", first.join(" + "));
        if !second.is_empty() {
            write!(e, " + T::splat({c2:?}) * ({})", second.join(" + ")).unwrap();
        }
        writeln!(body, "    let t{k} = ({e}) * inv_r2;").unwrap();
    }
    for (k, n) in terms.iter().enumerate() {
        let f: f64 = n.iter().map(|&a| factorial(a)).product();
        writeln!(body, "    out[{k}] = t{k} * T::splat({f:?});").unwrap();
    }
    writeln!(
        out,
        "/// Derivatives of 1/r of order {order} ({len} terms), written out."
    )
    .unwrap();
    // (the lane orders are inlined into their dispatched passes, `lane_pass`)
    let inline = if order <= MAX_LANE_ORDER {
        "#[inline(always)]\n"
    } else {
        ""
    };
    writeln!(out, "#[allow(clippy::all)]\n{inline}pub fn derivatives_{order}<T: Lane>(r: [T; 3], out: &mut [T]) {{\n{body}}}\n").unwrap();
}

/// The one-way M2L kernel of `order` into a sink: L[k] += Σ_n (−1)^|n| M[n] D[n+k], generic
/// over the lane type.
fn m2l_sink(order: usize, out: &mut String) {
    let terms = multi_indices(order);
    let len = terms.len();
    let mut body = String::new();
    for name in ["d", "m"] {
        writeln!(
            body,
            "    let {name}: &[T; {len}] = {name}.try_into().unwrap();"
        )
        .unwrap();
    }
    writeln!(body, "    let l: &mut [T; {len}] = l.try_into().unwrap();").unwrap();
    for (k, nk) in terms.iter().enumerate() {
        let mut e = format!("l[{k}]");
        for (n, nn) in terms.iter().enumerate() {
            let sum = [nk[0] + nn[0], nk[1] + nn[1], nk[2] + nn[2]];
            if sum.iter().sum::<usize>() > order {
                continue;
            }
            let sign = if (nn[0] + nn[1] + nn[2]) % 2 == 0 {
                '+'
            } else {
                '-'
            };
            write!(e, " {sign} m[{n}] * d[{}]", term_position(sum)).unwrap();
        }
        writeln!(body, "    l[{k}] = {e};").unwrap();
    }
    writeln!(
        out,
        "/// One-way M2L of order {order} ({len} terms) into a sink, written out."
    )
    .unwrap();
    writeln!(out, "#[allow(clippy::all)]\n#[inline(always)]\npub fn m2l_sink_{order}<T: Lane>(d: &[T], m: &[T], l: &mut [T]) {{\n{body}}}\n").unwrap();
}

/// One eight-lane pass of `order` (derivatives, then the one-way M2L into the sink's lanes) as
/// a `lane_kernel!`: compiled for AVX2 / AVX-512 and chosen at run time.
fn lane_pass(order: usize, out: &mut String) {
    writeln!(out, "talus_core::lane_kernel! {{\n    /// Eight lanes of order {order}: D(R), then L += M2L(D, M).\n    #[allow(clippy::all)]\n    pub fn lane_pass_{order}(r: [F64x8; 3], d: &mut [F64x8], m: &[F64x8], l: &mut [F64x8]) {{\n        derivatives_{order}::<F64x8>(r, d);\n        m2l_sink_{order}::<F64x8>(d, m, l);\n    }}\n}}\n").unwrap();
}

fn main() {
    let mut out = String::from("// Generated by plugins/build.rs: do not edit.\n\n");
    writeln!(
        out,
        "/// Highest order with written-out kernels.\npub const MAX_ORDER: usize = {MAX_ORDER};\n"
    )
    .unwrap();
    writeln!(out, "use super::{{F64x8, Lane}};\n").unwrap();
    for order in 1..=MAX_ORDER {
        m2l(order, &mut out);
        derivatives(order, &mut out);
        if order <= MAX_LANE_ORDER {
            m2l_sink(order, &mut out);
            lane_pass(order, &mut out);
        }
    }
    let arms = |top: usize, f: &dyn Fn(usize) -> String| -> String {
        (1..=top)
            .map(|p| format!("        {p} => Some({}),\n", f(p)))
            .collect()
    };
    let m2l_arms = arms(MAX_ORDER, &|p| format!("m2l_{p}"));
    let d_arms = arms(MAX_ORDER, &|p| format!("derivatives_{p}::<f64>"));
    let lane_arms = arms(MAX_LANE_ORDER, &|p| format!("lane_pass_{p}"));
    writeln!(out, "/// A mutual M2L kernel: (D, M_A, L_A, M_B, L_B).\npub type M2l = fn(&[f64], &[f64], &mut [f64], &[f64], &mut [f64]);").unwrap();
    writeln!(
        out,
        "/// A derivatives kernel: (R, D).\npub type Derivatives = fn([f64; 3], &mut [f64]);"
    )
    .unwrap();
    writeln!(out, "/// An eight-lane pass: derivatives D(R), then L += M2L(D, M): (R, D, M, L).\npub type LaneKernels = fn([F64x8; 3], &mut [F64x8], &[F64x8], &mut [F64x8]);").unwrap();
    writeln!(out, "/// The written-out M2L of `order`, if generated.\npub fn m2l_kernel(order: usize) -> Option<M2l> {{\n    match order {{\n{m2l_arms}        _ => None,\n    }}\n}}\n").unwrap();
    writeln!(out, "/// The written-out derivatives of `order`, if generated.\npub fn derivatives_kernel(order: usize) -> Option<Derivatives> {{\n    match order {{\n{d_arms}        _ => None,\n    }}\n}}\n").unwrap();
    writeln!(out, "/// The eight-lane kernels of `order`, if generated.\npub fn lane_kernels(order: usize) -> Option<LaneKernels> {{\n    match order {{\n{lane_arms}        _ => None,\n    }}\n}}").unwrap();
    let path =
        std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("cartesian_kernels.rs");
    std::fs::write(path, out).unwrap();
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed=src/fields/multi_index.rs");
}
