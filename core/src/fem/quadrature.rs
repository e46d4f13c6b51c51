//! Quadrature rules on the reference tetrahedron {ξ, η, ζ ≥ 0, ξ + η + ζ ≤ 1} (volume 1/6).

/// Points (ξ, η, ζ) and weights of a rule on the reference tetrahedron; the weights sum to
/// its volume 1/6.
#[derive(Debug, Clone)]
pub struct TetRule {
    /// Quadrature points in reference coordinates.
    pub points: Vec<[f64; 3]>,
    /// Their weights.
    pub weights: Vec<f64>,
}

impl TetRule {
    /// The symmetric 4-point rule, exact for polynomials of degree 2 (the stiffness of a
    /// straight-sided quadratic element): barycentric (a, b, b, b) and permutations,
    /// a = (5 + 3√5)/20, b = (5 − √5)/20, each weight 1/24.
    pub fn degree_two() -> Self {
        let a = (5.0 + 3.0 * 5f64.sqrt()) / 20.0;
        let b = (5.0 - 5f64.sqrt()) / 20.0;
        Self {
            points: vec![[b, b, b], [a, b, b], [b, a, b], [b, b, a]],
            weights: vec![1.0 / 24.0; 4],
        }
    }

    /// The conical-product (Stroud) rule with `n` Gauss-Legendre points per direction:
    /// the unit cube (u, v, w) mapped by ξ = u, η = v(1 − u), ζ = w(1 − u)(1 − v), whose
    /// Jacobian (1 − u)²(1 − v) joins the weights. Exact for polynomials of degree 2n − 3.
    pub fn conical(n: usize) -> Self {
        let (x, w) = gauss_legendre_unit(n);
        let mut rule = Self {
            points: Vec::with_capacity(n * n * n),
            weights: Vec::with_capacity(n * n * n),
        };
        for (&u, &wu) in x.iter().zip(&w) {
            for (&v, &wv) in x.iter().zip(&w) {
                for (&s, &ws) in x.iter().zip(&w) {
                    rule.points
                        .push([u, v * (1.0 - u), s * (1.0 - u) * (1.0 - v)]);
                    rule.weights
                        .push(wu * wv * ws * (1.0 - u) * (1.0 - u) * (1.0 - v));
                }
            }
        }
        rule
    }
}

/// Gauss-Legendre nodes and weights on [0, 1] (`n` ≥ 1 points, exact to degree 2n − 1), by
/// Newton's iteration on the Legendre polynomial from Chebyshev guesses.
pub fn gauss_legendre_unit(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut nodes, mut weights) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut derivative = 1.0;
        for _ in 0..100 {
            let (p, dp) = legendre(n, x);
            derivative = dp;
            let step = p / dp;
            x -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        let (_, dp) = legendre(n, x);
        if dp.is_finite() {
            derivative = dp;
        }
        nodes.push(0.5 * (1.0 - x));
        weights.push(1.0 / ((1.0 - x * x) * derivative * derivative));
    }
    (nodes, weights)
}

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ ξ^a η^b ζ^c over the reference tetrahedron = a! b! c! / (a + b + c + 3)!.
    fn monomial_integral(a: u32, b: u32, c: u32) -> f64 {
        let f = |n: u32| (1..=n).map(f64::from).product::<f64>();
        f(a) * f(b) * f(c) / f(a + b + c + 3)
    }

    fn integrate(rule: &TetRule, a: i32, b: i32, c: i32) -> f64 {
        rule.points
            .iter()
            .zip(&rule.weights)
            .map(|(p, w)| w * p[0].powi(a) * p[1].powi(b) * p[2].powi(c))
            .sum()
    }

    #[test]
    fn rules_integrate_monomials_to_their_degree() {
        for (rule, degree) in [
            (TetRule::degree_two(), 2),
            (TetRule::conical(3), 3),
            (TetRule::conical(4), 5),
        ] {
            for a in 0..=degree {
                for b in 0..=degree - a {
                    for c in 0..=degree - a - b {
                        let got = integrate(&rule, a as i32, b as i32, c as i32);
                        let want = monomial_integral(a, b, c);
                        assert!((got - want).abs() < 1e-14, "{a} {b} {c}: {got} vs {want}");
                    }
                }
            }
        }
        // and the degree-two rule is not exact beyond
        let (got, want) = (
            integrate(&TetRule::degree_two(), 3, 0, 0),
            monomial_integral(3, 0, 0),
        );
        assert!((got - want).abs() > 1e-6);
    }
}
