//! The attention parameters (the `[attention]` section), with the defaults of docs/attention.md.

use serde::{Deserialize, Serialize};

/// A parameter that is out of range or inconsistent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid value for `{key}`: {reason}")]
pub struct AttentionConfigError {
    /// Dotted key, e.g. `attention.ior.sigma`.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

fn err(key: &str, reason: impl Into<String>) -> AttentionConfigError {
    AttentionConfigError {
        key: format!("attention.{key}"),
        reason: reason.into(),
    }
}

fn finite_positive(key: &str, v: f32) -> Result<(), AttentionConfigError> {
    if !v.is_finite() || v <= 0.0 {
        return Err(err(key, format!("{v} must be a finite number > 0")));
    }
    Ok(())
}

/// Every parameter of the attentional system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttentionConfig {
    /// Weights of the bottom-up maps F_R, F_G, F_B, F_D.
    pub bottom_up_weights: [f32; 4],
    /// Weight of the emphasised top-down map (4 = as much as all bottom-up maps).
    pub top_down_gain: f32,
    /// Farthest depth that counts as near, metres.
    pub d_max: f32,
    /// Map values below this are set to 0.
    pub min_value: f32,
    /// The winner counts only if its salience exceeds this.
    pub winner_threshold: f32,
    /// Upper edges of the top-down bands of the relative error e.
    pub bands: [f32; 4],
    /// Map value in each band (e below `bands[i]`); 0 beyond the last band.
    pub band_values: [f32; 4],
    /// F_reg outside the goal region at Chebyshev distance 1, 2, 3 cells.
    pub region_falloff: [f32; 3],
    /// Inhibition of return.
    pub ior: IorConfig,
}

impl Default for AttentionConfig {
    fn default() -> Self {
        Self {
            bottom_up_weights: [1.0; 4],
            top_down_gain: 4.0,
            d_max: 10.0,
            min_value: 0.001,
            winner_threshold: 0.001,
            bands: [0.2, 0.4, 0.6, 0.8],
            band_values: [1.0, 0.75, 0.5, 0.25],
            region_falloff: [0.75, 0.5, 0.25],
            ior: IorConfig::default(),
        }
    }
}

/// The excitation and inhibition windows of a winner's trace, in agent steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IorConfig {
    /// Δ at which a trace starts to excite.
    pub excite_start: u32,
    /// Δ at which it switches to inhibiting (bottom-up winners only).
    pub inhibit_start: u32,
    /// Δ at which it is dropped.
    pub forget: u32,
    /// Slow time constant of f(x) = e^(−x/τs) − e^(−x/τf), steps.
    pub tau_slow: f32,
    /// Fast time constant, steps.
    pub tau_fast: f32,
    /// Spread of a trace to its neighbours, cells.
    pub sigma: f32,
    /// M is clamped to [0, m_max].
    pub m_max: f32,
}

impl Default for IorConfig {
    fn default() -> Self {
        Self {
            excite_start: 10,
            inhibit_start: 20,
            forget: 40,
            tau_slow: 5.0,
            tau_fast: 0.5,
            sigma: 1.0,
            m_max: 2.0,
        }
    }
}

impl AttentionConfig {
    /// Range- and order-checks every parameter.
    pub fn validate(&self) -> Result<(), AttentionConfigError> {
        for (i, w) in self.bottom_up_weights.iter().enumerate() {
            if !w.is_finite() || *w < 0.0 {
                return Err(err(
                    &format!("bottom_up_weights[{i}]"),
                    format!("{w} must be ≥ 0"),
                ));
            }
        }
        if self.bottom_up_weights.iter().sum::<f32>() <= 0.0 {
            return Err(err("bottom_up_weights", "at least one weight must be > 0"));
        }
        if !self.top_down_gain.is_finite() || self.top_down_gain < 0.0 {
            return Err(err(
                "top_down_gain",
                format!("{} must be ≥ 0", self.top_down_gain),
            ));
        }
        finite_positive("d_max", self.d_max)?;
        for (key, v) in [
            ("min_value", self.min_value),
            ("winner_threshold", self.winner_threshold),
        ] {
            if !(0.0..1.0).contains(&v) {
                return Err(err(key, format!("{v} must lie in [0, 1)")));
            }
        }
        let mut last = 0.0;
        for (i, b) in self.bands.iter().enumerate() {
            if !b.is_finite() || *b <= last {
                return Err(err(
                    &format!("bands[{i}]"),
                    format!("{b}: the bands must be positive and strictly increasing"),
                ));
            }
            last = *b;
        }
        let mut last = f32::INFINITY;
        for (key, values) in [
            ("band_values", &self.band_values[..]),
            ("region_falloff", &self.region_falloff[..]),
        ] {
            last = last.min(1.0);
            for (i, v) in values.iter().enumerate() {
                if !(0.0..=1.0).contains(v) || *v > last {
                    return Err(err(
                        &format!("{key}[{i}]"),
                        format!("{v}: values must lie in [0, 1] and not increase"),
                    ));
                }
                last = *v;
            }
            last = f32::INFINITY;
        }
        let ior = &self.ior;
        if !(ior.excite_start < ior.inhibit_start && ior.inhibit_start < ior.forget) {
            return Err(err(
                "ior",
                "the windows must satisfy excite_start < inhibit_start < forget",
            ));
        }
        if ior.forget > 1000 {
            return Err(err("ior.forget", "at most 1000 steps"));
        }
        finite_positive("ior.tau_slow", ior.tau_slow)?;
        finite_positive("ior.tau_fast", ior.tau_fast)?;
        finite_positive("ior.sigma", ior.sigma)?;
        finite_positive("ior.m_max", ior.m_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(AttentionConfig::default().validate(), Ok(()));
    }

    fn key_of(c: &AttentionConfig) -> String {
        c.validate().unwrap_err().key
    }

    #[test]
    fn negative_weight_is_rejected() {
        let mut c = AttentionConfig::default();
        c.bottom_up_weights[2] = -1.0;
        assert_eq!(key_of(&c), "attention.bottom_up_weights[2]");
    }

    #[test]
    fn band_out_of_order_is_rejected() {
        let c = AttentionConfig {
            bands: [0.2, 0.6, 0.4, 0.8],
            ..Default::default()
        };
        assert_eq!(key_of(&c), "attention.bands[2]");
        let c = AttentionConfig {
            band_values: [1.0, 0.5, 0.75, 0.25],
            ..Default::default()
        };
        assert_eq!(key_of(&c), "attention.band_values[2]");
    }

    #[test]
    fn non_positive_sigma_is_rejected() {
        for s in [0.0, -1.0, f32::NAN] {
            let mut c = AttentionConfig::default();
            c.ior.sigma = s;
            assert_eq!(key_of(&c), "attention.ior.sigma");
        }
    }

    #[test]
    fn windows_out_of_order_are_rejected() {
        let mut c = AttentionConfig::default();
        c.ior.inhibit_start = 5;
        assert_eq!(key_of(&c), "attention.ior");
    }

    #[test]
    fn unknown_key_is_rejected() {
        let e = toml::from_str::<AttentionConfig>("top_down_gian = 2.0").unwrap_err();
        assert!(e.to_string().contains("top_down_gian"));
    }
}
