//! Lane loops compiled for the widest SIMD units the CPU running them has, chosen at run time.
//!
//! A build for baseline x86-64 (SSE2) runs on any x86-64 machine (a cluster's login and
//! compute nodes may differ), and still gets wide lane loops where they matter. The hot lane
//! loops (the contact slots' `apply`, the chunk pass, the integrator's kicks and drift) are
//! written as
//! [`lane_kernel!`](crate::lane_kernel) functions: the macro compiles the body three times,
//! for the build's target, for AVX2 + FMA and for AVX-512, and calls the widest one the CPU
//! runs (detected once, [`level`]). The body is inlined into each copy, so its loops are
//! vectorised for those units; nothing else changes. A user's plugin crate gets the same fast
//! paths by writing its own lane loops the same way:
//!
//! ```
//! talus_core::lane_kernel! {
//!     /// Scale `x` by `k` in place.
//!     fn scale(x: &mut [f64], k: f64) {
//!         x.iter_mut().for_each(|v| *v *= k);
//!     }
//! }
//! let mut x = [1.0, 2.0];
//! scale(&mut x, 2.0);
//! assert_eq!(x, [2.0, 4.0]);
//! ```
//!
//! (A closure passed to a function compiled with more features is not enough: rustc calls the
//! closure from every arm of the dispatch, so LLVM keeps it out of line, compiled for the
//! baseline, and the wide copies gain nothing. Measured: 533 ymm instructions in such a build
//! against 25 747 in a native one, and no speed-up.)
//!
//! Results do not depend on the level: Rust never contracts `a * b + c` into a fused
//! multiply-add on its own, so every lane computes the same IEEE operations at every level
//! (the benchmark bed's state fingerprint is the same for every build and level). A build with
//! `-C target-cpu=native` still works; its three copies are then alike.

use std::sync::atomic::{AtomicU8, Ordering};

/// The instruction sets a lane loop may be compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// What the build targets (SSE2 on baseline x86-64; any non-x86-64 target).
    Base,
    /// AVX2 with FMA (x86-64-v3).
    Avx2,
    /// AVX-512 F, VL, DQ and BW (x86-64-v4).
    Avx512,
}

/// The cached level: 0 unknown, else `Level as u8 + 1`.
static LEVEL: AtomicU8 = AtomicU8::new(0);

/// The widest level this CPU runs, detected once. `TALUS_SIMD=base|avx2|avx512` caps it (for
/// comparisons; a level the CPU lacks is never chosen).
pub fn level() -> Level {
    match LEVEL.load(Ordering::Relaxed) {
        1 => Level::Base,
        2 => Level::Avx2,
        3 => Level::Avx512,
        _ => {
            let found = detect().min(cap_from_env());
            LEVEL.store(found as u8 + 1, Ordering::Relaxed);
            found
        }
    }
}

/// The level the environment allows (`TALUS_SIMD`), `Avx512` if unset; an unknown value
/// caps nothing and is reported once on stderr (the CLI refuses it up front, see
/// [`env_cap`]).
fn cap_from_env() -> Level {
    env_cap()
        .unwrap_or_else(|e| {
            eprintln!("talus: {e}; ignored");
            None
        })
        .unwrap_or(Level::Avx512)
}

/// The cap `TALUS_SIMD` sets: `None` if unset or empty, an error naming the allowed values
/// for anything but `base`, `avx2` or `avx512`.
pub fn env_cap() -> Result<Option<Level>, String> {
    match std::env::var("TALUS_SIMD") {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(v)) => Err(format!(
            "TALUS_SIMD={v:?}: allowed values are base, avx2 and avx512"
        )),
        Ok(v) => parse_cap(&v),
    }
}

/// A `TALUS_SIMD` value as a cap (`""` caps nothing).
fn parse_cap(v: &str) -> Result<Option<Level>, String> {
    match v {
        "" => Ok(None),
        "base" => Ok(Some(Level::Base)),
        "avx2" => Ok(Some(Level::Avx2)),
        "avx512" => Ok(Some(Level::Avx512)),
        other => Err(format!(
            "TALUS_SIMD={other}: allowed values are base, avx2 and avx512"
        )),
    }
}

#[cfg(target_arch = "x86_64")]
fn detect() -> Level {
    if is_x86_feature_detected!("avx512f")
        && is_x86_feature_detected!("avx512vl")
        && is_x86_feature_detected!("avx512dq")
        && is_x86_feature_detected!("avx512bw")
    {
        Level::Avx512
    } else if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
        Level::Avx2
    } else {
        Level::Base
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> Level {
    Level::Base
}

/// Define a function whose body is compiled for the baseline, for AVX2 + FMA and for AVX-512,
/// and which runs the widest copy this CPU has ([`level`]); see the module notes. The
/// arguments must be plain `name: Type` pairs (no patterns, no generics, no `self`: a method
/// passes `self` on as an argument of a concrete type). The body is inlined into every copy;
/// what it calls is inlined too where the compiler can (mark small helpers `#[inline]`).
#[macro_export]
macro_rules! lane_kernel {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn kernel($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                kernel($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2,fma")]
            unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
                kernel($($arg),*)
            }
            match $crate::simd::level() {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: the CPU has these features (`level` detected them)
                $crate::simd::Level::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: as above
                $crate::simd::Level::Avx2 => unsafe { avx2($($arg),*) },
                _ => kernel($($arg),*),
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three names cap, empty caps nothing, and anything else is refused with the
    /// allowed values.
    #[test]
    fn simd_caps_parse_and_unknown_values_are_refused() {
        assert_eq!(parse_cap("base"), Ok(Some(Level::Base)));
        assert_eq!(parse_cap("avx2"), Ok(Some(Level::Avx2)));
        assert_eq!(parse_cap("avx512"), Ok(Some(Level::Avx512)));
        assert_eq!(parse_cap(""), Ok(None));
        let e = parse_cap("avx3").unwrap_err();
        assert!(
            e.contains("TALUS_SIMD=avx3") && e.contains("base, avx2 and avx512"),
            "{e}"
        );
    }

    crate::lane_kernel! {
        /// A loop with a multiply-add per lane: equal bits at every level show that nothing
        /// was fused.
        fn mul_add(x: &[f64], y: &mut [f64]) {
            for (yk, xk) in y.iter_mut().zip(x) {
                *yk = xk * 1.000_000_1 + xk * xk * 0.3;
            }
        }
    }

    #[test]
    fn the_kernel_matches_its_scalar_arithmetic_to_the_bit() {
        let x: Vec<f64> = (0..1003).map(|k| (k as f64 * 0.37).sin()).collect();
        let mut y = vec![0.0; x.len()];
        mul_add(&x, &mut y);
        for (yk, xk) in y.iter().zip(&x) {
            let scalar = std::hint::black_box(*xk) * 1.000_000_1 + xk * xk * 0.3;
            assert_eq!(yk.to_bits(), scalar.to_bits());
        }
        assert!(level() <= detect());
    }
}
