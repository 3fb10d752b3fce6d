//! The scenario's drilling operation over time: set-point schedules, formation layers and
//! the autodriller (see docs/operations.md).

use super::DriveSpec;
use serde::{Deserialize, Serialize};

/// What moves the hook (the travelling block).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HookMode {
    /// The hook advances with the hole bottom, so the static WOB it sets is held while
    /// drilling (the paper's quasi-steady drilling); WOB set points move it.
    Hold,
    /// The autodriller sets the block speed to hold its WOB (or ROP) set point.
    Autodriller,
}

/// One `[[schedule]]` entry: from `at_s` on, each given set point ramps linearly from its
/// value at `at_s` to the new one over `ramp_s` (0 = a step).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleEntry {
    /// Start time (s), ≥ 0; entries in order of time.
    pub at_s: f64,
    #[serde(default)]
    /// Ramp time to the new set points (s); 0 = a step.
    pub ramp_s: f64,
    /// Rotary speed set point ω_d (rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotary_speed_rad_s: Option<f64>,
    /// Applied WOB (N): with the hook held, the hook moves so that the static WOB is
    /// this; with the autodriller, its set point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wob_n: Option<f64>,
    /// Block speed in the ground frame (m/s, positive down = slack off, negative = pick
    /// up); the hook is free from then on (it no longer follows the hole bottom).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hook_speed_m_s: Option<f64>,
    /// Hand the hook to the autodriller, or hold it where it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hook: Option<HookMode>,
    /// Mean mud flow Q_m (m³/s); the pump pulsation scales with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mud_flow_m3_s: Option<f64>,
    /// Switch the drive (any drive through the DC motor), e.g. `{ kind = "strs-motor" }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveSpec>,
    /// A label for events.csv and the overview picture.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

impl ScheduleEntry {
    /// A short text of what the entry changes.
    pub fn describe(&self) -> String {
        let mut parts = vec![];
        if let Some(w) = self.rotary_speed_rad_s {
            parts.push(format!("rotary speed → {w} rad/s"));
        }
        if let Some(w) = self.wob_n {
            parts.push(format!("WOB → {} kN", w * 1e-3));
        }
        if let Some(v) = self.hook_speed_m_s {
            parts.push(format!("hook speed → {v} m/s"));
        }
        if let Some(h) = self.hook {
            parts.push(match h {
                HookMode::Hold => "hook held".into(),
                HookMode::Autodriller => "autodriller on".into(),
            });
        }
        if let Some(q) = self.mud_flow_m3_s {
            parts.push(format!("mud flow → {q} m³/s"));
        }
        if let Some(d) = &self.drive {
            parts.push(format!("drive → {}", d.name()));
        }
        let mut text = parts.join(", ");
        if self.ramp_s > 0.0 {
            text.push_str(&format!(" over {} s", self.ramp_s));
        }
        if !self.note.is_empty() {
            text = format!("{}: {text}", self.note);
        }
        text
    }
}

/// One `[[rock.layer]]`: from a hole depth `top_m` (or, for quick studies, a time `at_s`)
/// on, the given `[rock]` fields take new values; the others keep the `[rock]` values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RockLayer {
    #[serde(default, skip_serializing_if = "String::is_empty")]
    /// The layer's name (default "layer k").
    pub name: String,
    /// Measured depth of the layer's top (m), below the start depth `string.depth_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub top_m: Option<f64>,
    /// Or the time the bit enters it (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_s: Option<f64>,
    /// The `[rock]` fields this layer overrides.
    #[serde(flatten)]
    pub overrides: toml::Table,
}

/// The autodriller: a PI loop on the WOB read from the hook load (the driller's weight
/// indicator, zeroed off bottom), setting the block speed within a speed limit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Autodriller {
    /// Engaged from the start (else from a schedule entry `hook = "autodriller"`).
    pub enabled: bool,
    /// WOB set point (N); 0 = `operation.wob_n`.
    pub wob_n: f64,
    /// ROP set point (m/h); 0 = WOB mode. In ROP mode the block feeds at this rate unless
    /// the WOB would exceed `wob_n` (which is then the limit).
    pub rop_m_h: f64,
    /// Largest block speed either way (m/s): the rate limit of the hook.
    pub max_hook_speed_m_s: f64,
    /// Tuning: the WOB loop's time constant (s) gives the proportional gain
    /// k_p = 1 / (τ k_s), k_s the static stiffness from hook to rock; the integral time (s)
    /// gives k_i = k_p / T_i.
    pub response_time_s: f64,
    /// The WOB loop's integral time T_i (s).
    pub integral_time_s: f64,
}

impl Default for Autodriller {
    fn default() -> Self {
        Autodriller {
            enabled: false,
            wob_n: 0.0,
            rop_m_h: 0.0,
            max_hook_speed_m_s: 0.05,
            response_time_s: 5.0,
            integral_time_s: 20.0,
        }
    }
}
