//! A calibration: the bulk cohesion c and friction angle φ that the virtual laboratory measured
//! for one material at several interparticle tensile strengths σ_yy (`talus lab` with
//! `[calibration] tensile_strengths`), read back to choose σ_yy for a wanted cohesion
//! (`[cohesion] mapping = "calibrated"`) and to judge a run with the measured strength.
//!
//! Between measured points c(σ_yy) and φ(σ_yy) are interpolated linearly; outside the
//! measured range nothing is extrapolated (an error names the range instead).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One measured point of the curve, for one criterion (stress in the lab's units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPoint {
    /// Interparticle tensile strength σ_yy (stress).
    pub tensile_strength: f64,
    /// Fitted bulk cohesion (stress).
    pub cohesion: f64,
    /// Its standard error (stress).
    pub cohesion_error: f64,
    /// Fitted friction angle, degrees.
    pub friction_angle_deg: f64,
}

/// The measured c(σ_yy) and φ(σ_yy) of one material under one criterion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Where it was read from.
    pub source: PathBuf,
    /// The criterion's label whose fits these are.
    pub criterion: String,
    /// The points, by increasing σ_yy.
    pub points: Vec<CalibrationPoint>,
}

impl Calibration {
    /// Read the calibration of a `talus lab` run (its output directory or its `summary.json`)
    /// for the criterion labelled `criterion`.
    pub fn load(path: &Path, criterion: &str) -> Result<Self, String> {
        let file = if path.is_dir() {
            path.join("summary.json")
        } else {
            path.to_path_buf()
        };
        let text = std::fs::read_to_string(&file).map_err(|e| {
            format!(
                "cannot read the calibration {}: {e} (run `talus lab` with [calibration] tensile_strengths to make one)",
                file.display()
            )
        })?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a lab summary: {e}", file.display()))?;
        Self::from_summary(&v, criterion)
            .map(|mut c| {
                c.source = file.clone();
                c
            })
            .map_err(|e| format!("{}: {e}", file.display()))
    }

    /// Read the `calibration.points` of a lab summary for one criterion.
    pub fn from_summary(v: &serde_json::Value, criterion: &str) -> Result<Self, String> {
        let points = v["calibration"]["points"]
            .as_array()
            .ok_or("no calibration.points: a lab run without [calibration] tensile_strengths")?;
        let mut out = Vec::new();
        for p in points {
            let f = &p["fit"][criterion];
            if f.is_null() {
                let have: Vec<&String> = p["fit"]
                    .as_object()
                    .map(|o| o.keys().collect())
                    .unwrap_or_default();
                return Err(format!(
                    "no fit for criterion \"{criterion}\" (the lab fitted {have:?}; add it to the lab's criteria)"
                ));
            }
            let num = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
            out.push(CalibrationPoint {
                tensile_strength: num(&p["tensile_strength"]),
                cohesion: num(&f["cohesion"]),
                cohesion_error: num(&f["cohesion_error"]),
                friction_angle_deg: num(&f["friction_angle_deg"]),
            });
        }
        if out.len() < 2
            || out
                .iter()
                .any(|p| !(p.tensile_strength.is_finite() && p.cohesion.is_finite()))
            || out
                .windows(2)
                .any(|w| w[1].tensile_strength <= w[0].tensile_strength)
        {
            return Err(
                "calibration.points must hold two or more finite points by increasing sigma_yy"
                    .into(),
            );
        }
        Ok(Self {
            source: PathBuf::new(),
            criterion: criterion.into(),
            points: out,
        })
    }

    /// The measured (c, φ in degrees) at σ_yy, interpolated; `None` outside the measured range.
    pub fn strength_at(&self, sigma: f64) -> Option<(f64, f64)> {
        let w = self
            .points
            .windows(2)
            .find(|w| (w[0].tensile_strength..=w[1].tensile_strength).contains(&sigma))?;
        let t = (sigma - w[0].tensile_strength) / (w[1].tensile_strength - w[0].tensile_strength);
        let lerp = |a: f64, b: f64| a + t * (b - a);
        Some((
            lerp(w[0].cohesion, w[1].cohesion),
            lerp(w[0].friction_angle_deg, w[1].friction_angle_deg),
        ))
    }

    /// σ_yy whose measured cohesion is `cohesion`: zero for a cohesionless region, else the
    /// first crossing of the measured curve (linear between points).
    pub fn tensile_strength_for(&self, cohesion: f64) -> Result<f64, String> {
        if cohesion <= 0.0 {
            return Ok(0.0);
        }
        for w in self.points.windows(2) {
            let (a, b) = (w[0].cohesion, w[1].cohesion);
            if (a.min(b)..=a.max(b)).contains(&cohesion) && a != b {
                let t = (cohesion - a) / (b - a);
                return Ok(
                    w[0].tensile_strength + t * (w[1].tensile_strength - w[0].tensile_strength)
                );
            }
        }
        let (first, last) = (self.points[0], self.points[self.points.len() - 1]);
        Err(format!(
            "cohesion {cohesion} lies outside the calibration {} ({} measured c from {:.4} at sigma_yy {} to {:.4} at sigma_yy {}); extend its tensile_strengths",
            self.source.display(),
            self.criterion,
            first.cohesion,
            first.tensile_strength,
            last.cohesion,
            last.tensile_strength
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve() -> Calibration {
        let v = serde_json::json!({"calibration": {"points": [
            {"tensile_strength": 0.0, "fit": {"MC": {"cohesion": 0.001, "cohesion_error": 0.002, "friction_angle_deg": 30.0}}},
            {"tensile_strength": 1.0, "fit": {"MC": {"cohesion": 0.1, "cohesion_error": 0.01, "friction_angle_deg": 32.0}}},
            {"tensile_strength": 3.0, "fit": {"MC": {"cohesion": 0.5, "cohesion_error": 0.02, "friction_angle_deg": 36.0}}},
        ]}});
        Calibration::from_summary(&v, "MC").unwrap()
    }

    #[test]
    fn inverse_interpolation_returns_the_measured_points_and_their_chords() {
        let c = curve();
        assert!((c.tensile_strength_for(0.1).unwrap() - 1.0).abs() < 1e-12);
        assert!((c.tensile_strength_for(0.3).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(c.tensile_strength_for(0.0).unwrap(), 0.0);
        let (coh, phi) = c.strength_at(2.0).unwrap();
        assert!((coh - 0.3).abs() < 1e-12 && (phi - 34.0).abs() < 1e-12);
        // round trip
        let s = c.tensile_strength_for(0.27).unwrap();
        assert!((c.strength_at(s).unwrap().0 - 0.27).abs() < 1e-12);
    }

    #[test]
    fn no_extrapolation_and_no_silent_criterion() {
        let c = curve();
        let e = c.tensile_strength_for(0.6).unwrap_err();
        assert!(e.contains("outside") && e.contains("0.5000"), "{e}");
        assert!(c.strength_at(3.5).is_none());
        let v = serde_json::json!({"calibration": {"points": [
            {"tensile_strength": 0.0, "fit": {"MC": {"cohesion": 0.0}}},
            {"tensile_strength": 1.0, "fit": {"MC": {"cohesion": 0.1}}}]}});
        let e = Calibration::from_summary(&v, "DP").unwrap_err();
        assert!(e.contains("\"DP\"") && e.contains("MC"), "{e}");
        let none = serde_json::json!({"tests": []});
        assert!(Calibration::from_summary(&none, "MC").is_err());
    }
}
