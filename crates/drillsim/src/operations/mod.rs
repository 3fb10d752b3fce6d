//! Drilling operations over time (docs/operations.md): the set points a schedule moves
//! (rotary speed, hook, mud flow, the drive), the autodriller, and the formation layers.
//!
//! The simulation reads the set points at every evaluation (a few ramps: no allocation,
//! no look-up) and applies the schedule's entries, and the ends of their ramps, at event
//! times the integrator locates, so a ramp reaches its value exactly at its end.

use crate::model::{Drillstring, LayerStart, ModelError, StateIndex};
use crate::record::table::Imposed;
use crate::scenario::{HookMode, ScheduleEntry};

/// A set point moving linearly from `from` at `t0` to `to` at `t1`.
///
/// Past `t1` the ramp extrapolates until the schedule ends it ([`Operation::advance`], at
/// the event the integrator locates at `t1`): the step that crosses `t1` then integrates a
/// smooth vector field and the end state is interpolated exactly, not across a kink.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t1: f64,
    /// Value at and before `t0`.
    pub from: f64,
    /// Value at `t1`.
    pub to: f64,
}

impl Ramp {
    /// A constant value.
    pub fn constant(v: f64) -> Self {
        Ramp {
            t0: f64::INFINITY,
            t1: f64::INFINITY,
            from: v,
            to: v,
        }
    }

    /// A ramp over `duration` from `t0`; a step when the duration is 0.
    pub fn new(t0: f64, duration: f64, from: f64, to: f64) -> Self {
        if duration > 0.0 {
            Ramp {
                t0,
                t1: t0 + duration,
                from,
                to,
            }
        } else {
            Ramp::constant(to)
        }
    }

    #[inline]
    /// The value at time t (extrapolated past `t1`).
    pub fn value(&self, t: f64) -> f64 {
        if t <= self.t0 {
            self.from
        } else {
            self.from + self.rate(t) * (t - self.t0)
        }
    }

    /// The slope from `t0` on (0 before it, and for a constant).
    #[inline]
    pub fn rate(&self, t: f64) -> f64 {
        if t >= self.t0 {
            (self.to - self.from) / (self.t1 - self.t0)
        } else {
            0.0
        }
    }

    /// Ends the ramp at its target once `t` has reached its end.
    fn settle(&mut self, t: f64) {
        if self.t1 <= t {
            *self = Ramp::constant(self.to);
        }
    }
}

/// What moves the hook.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hook {
    /// Held relative to the hole bottom: the ramp is its position (m, down, from the
    /// start), moved by WOB set points.
    Hold(Ramp),
    /// Free: the ramp is the block speed in the ground frame (m/s, down).
    Free(Ramp),
    /// The autodriller sets the block speed.
    Autodriller,
    /// Held where its static WOB is the recorded one (`[operation.wob_record]`): the
    /// position moves at Ẇ/k_s.
    Recorded,
}

/// The autodriller's law: PI on the WOB read from the hook load (the driller's weight
/// indicator, zeroed on the off-bottom hook load), block speed limited to ±`max_speed`,
/// anti-windup by back-calculation with the tracking time equal to the loop's time
/// constant. The integral term is kept in m/s (at steady drilling it is the feed rate).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AutodrillerLaw {
    /// k_s (N/m): the static stiffness from hook to rock the gains are tuned on.
    pub hook_stiffness_n_m: f64,
    /// k_p (m/s per N) and k_i (m/s² per N).
    pub kp: f64,
    /// k_i (m/s² per N).
    pub ki: f64,
    /// The block speed limit (m/s).
    pub max_speed_m_s: f64,
    /// The time constant of the WOB loop (s).
    pub tracking_time_s: f64,
    /// Off-bottom static hook load (N): the indicator's zero.
    pub zero_hook_load_n: f64,
    /// ROP mode: the feed rate (m/s) the block holds unless the WOB would exceed the set
    /// point.
    pub rop_m_s: Option<f64>,
}

impl AutodrillerLaw {
    /// The autodriller law of a model's `[autodriller]`.
    pub fn new(model: &Drillstring) -> Result<Self, ModelError> {
        let a = model.params().autodriller();
        let kp = 1.0 / (a.response_time_s * model.hook_stiffness());
        Ok(AutodrillerLaw {
            hook_stiffness_n_m: model.hook_stiffness(),
            kp,
            ki: if a.integral_time_s > 0.0 {
                kp / a.integral_time_s
            } else {
                0.0
            },
            max_speed_m_s: a.max_hook_speed_m_s,
            tracking_time_s: a.response_time_s,
            zero_hook_load_n: model.off_bottom_hook_load()?,
            rop_m_s: (a.rop_m_h > 0.0).then_some(a.rop_m_h / 3600.0),
        })
    }

    /// WOB as the weight indicator shows it (N).
    #[inline]
    pub fn indicated_wob(&self, hook_load: f64) -> f64 {
        self.zero_hook_load_n - hook_load
    }

    /// Block speed (m/s, down) and the rate of the integral term, for the measured hook
    /// load, the integral term and the WOB set point.
    #[inline]
    pub fn output(&self, hook_load: f64, integral: f64, wob_set: f64) -> (f64, f64) {
        let e = wob_set - self.indicated_wob(hook_load);
        let v_pi = self.kp * e + integral;
        let mut v = v_pi;
        if let Some(rop) = self.rop_m_s {
            v = v.min(rop);
        }
        v = v.clamp(-self.max_speed_m_s, self.max_speed_m_s);
        (v, self.ki * e + (v - v_pi) / self.tracking_time_s)
    }
}

/// The hook's state at an event, for bumpless changes of what moves it.
#[derive(Clone, Copy, Debug)]
pub struct HookNow {
    /// Position relative to the hole bottom (the hook-position state).
    pub position: f64,
    /// Block speed in the ground frame (m/s, down).
    pub ground_speed: f64,
}

/// The set points of a run and the schedule that moves them.
#[derive(Clone, Debug)]
pub struct Operation {
    /// The rotary speed set point ω_set (rad/s).
    pub omega: Ramp,
    /// The mean mud flow set point (m³/s).
    pub flow: Ramp,
    /// The autodriller's WOB set point.
    pub wob_set: Ramp,
    /// The hook's mode and motion.
    pub hook: Hook,
    /// Index into `Drillstring::layers` of the layer the bit is in.
    pub layer: usize,
    /// The autodriller's law.
    pub autodriller: AutodrillerLaw,
    /// The recorded static WOB (N) over the run, with [`Hook::Recorded`].
    pub recorded_wob: Option<Imposed>,
    schedule: Vec<ScheduleEntry>,
    next_entry: usize,
    breakpoints: Vec<f64>,
    next_breakpoint: usize,
    layer_starts: Vec<LayerStart>,
    start_depth_m: f64,
    hook_stiffness: f64,
    hook_zero_wob: f64,
}

impl Operation {
    /// The set points of a model at the start, with its schedule.
    pub fn new(model: &Drillstring) -> Result<Self, ModelError> {
        let s = model.params();
        let omega_d = s.operation().rotary_speed_rad_s;
        let from_rest = s.initial().state.from_rest();
        let omega = if from_rest && s.initial().ramp_s > 0.0 {
            Ramp::new(0.0, s.initial().ramp_s, 0.0, omega_d)
        } else {
            Ramp::constant(omega_d)
        };
        let mut breakpoints: Vec<f64> = vec![];
        if from_rest && s.initial().ramp_s > 0.0 {
            breakpoints.push(s.initial().ramp_s);
        }
        for e in s.schedule() {
            breakpoints.push(e.at_s);
            if e.ramp_s > 0.0 {
                breakpoints.push(e.at_s + e.ramp_s);
            }
        }
        breakpoints.sort_by(f64::total_cmp);
        breakpoints.dedup();
        let wob_set = s.autodriller_wob_n().unwrap_or(s.operation().wob_n);
        let autodriller = AutodrillerLaw::new(model)?;
        // The validation read the record; reading it here fails only if the file changed.
        let recorded_wob = match &s.operation().wob_record {
            Some(w) => Some(
                w.imposed(s.simulation().duration_s, s.operation().wob_n)
                    .map_err(|e| crate::scenario::ScenarioError::Invalid {
                        field: format!("operation.wob_record.{}", e.field),
                        value: e.value,
                        rule: e.rule,
                    })?,
            ),
            None => None,
        };
        let mut op = Operation {
            omega,
            flow: Ramp::constant(s.mud().flow_mean_m3_s),
            wob_set: Ramp::constant(wob_set),
            hook: if s.autodriller().enabled {
                Hook::Autodriller
            } else if recorded_wob.is_some() {
                Hook::Recorded
            } else {
                Hook::Hold(Ramp::constant(0.0))
            },
            layer: 0,
            autodriller,
            recorded_wob,
            schedule: s.schedule().to_vec(),
            next_entry: 0,
            breakpoints,
            next_breakpoint: 0,
            layer_starts: model.layers().iter().map(|l| l.start).collect(),
            start_depth_m: s.string().depth_m,
            hook_stiffness: model.hook_stiffness(),
            hook_zero_wob: model.hook_position_at_zero_wob(),
        };
        // Layers given by time from the start on.
        while op.time_to_layer(0.0, 0.0) <= 0.0 {
            op.layer += 1;
        }
        Ok(op)
    }

    /// Event function: time to the next schedule breakpoint (an entry or a ramp's end).
    #[inline]
    pub fn time_to_breakpoint(&self, t: f64) -> f64 {
        self.breakpoints
            .get(self.next_breakpoint)
            .map_or(1.0, |&b| b - t)
    }

    /// Whether the first breakpoint is at the start (then the caller applies it before
    /// integrating).
    pub fn due_at_start(&self) -> bool {
        self.breakpoints.first().is_some_and(|&b| b <= 0.0)
    }

    /// Hook velocity input and whether the hook is free, outside autodriller mode.
    #[inline]
    pub fn hook_command(&self, t: f64) -> (f64, f64) {
        match &self.hook {
            Hook::Hold(r) => (r.rate(t), 0.0),
            Hook::Free(r) => (r.value(t), 1.0),
            Hook::Autodriller => (0.0, 1.0),
            Hook::Recorded => (
                self.recorded_wob.as_ref().map_or(0.0, |w| w.slope_at(t)) / self.hook_stiffness,
                0.0,
            ),
        }
    }

    /// Applies the schedule entries due at `t` (and passes the ramp ends there); returns
    /// the indices of the entries applied. A WOB step (ramp 0) with the hook held moves
    /// the hook at once: the derrick spring's stretch and the hook position jump.
    pub fn advance(
        &mut self,
        t: f64,
        x: &mut [f64],
        idx: &StateIndex,
        now: HookNow,
    ) -> std::ops::Range<usize> {
        let due = |b: f64| b <= t + 1e-9 * t.abs().max(1.0);
        let first = self.next_entry;
        while self.next_entry < self.schedule.len() && due(self.schedule[self.next_entry].at_s) {
            let e = self.schedule[self.next_entry].clone();
            let r = e.ramp_s;
            if let Some(w) = e.rotary_speed_rad_s {
                self.omega = Ramp::new(t, r, self.omega.value(t), w);
            }
            if let Some(q) = e.mud_flow_m3_s {
                self.flow = Ramp::new(t, r, self.flow.value(t), q);
            }
            match e.hook {
                Some(HookMode::Hold) => self.hook = Hook::Hold(Ramp::constant(now.position)),
                Some(HookMode::Autodriller) => {
                    if self.hook != Hook::Autodriller {
                        // Bumpless: the integral term takes the block speed of now.
                        x[idx.autodriller_integral] = now.ground_speed;
                    }
                    self.hook = Hook::Autodriller;
                }
                None => {}
            }
            if let Some(v) = e.hook_speed_m_s {
                self.hook = Hook::Free(Ramp::new(t, r, now.ground_speed, v));
            }
            if let Some(w) = e.wob_n {
                if self.hook == Hook::Autodriller {
                    self.wob_set = Ramp::new(t, r, self.wob_set.value(t), w);
                } else {
                    let target = self.hook_zero_wob + w / self.hook_stiffness;
                    let position = x[idx.hook_position];
                    if r > 0.0 {
                        self.hook = Hook::Hold(Ramp::new(t, r, position, target));
                    } else {
                        x[idx.derrick] -= target - position;
                        x[idx.hook_position] = target;
                        self.hook = Hook::Hold(Ramp::constant(target));
                    }
                }
            }
            self.next_entry += 1;
        }
        while self.next_breakpoint < self.breakpoints.len()
            && due(self.breakpoints[self.next_breakpoint])
        {
            self.next_breakpoint += 1;
        }
        // Ramps that end now take their target exactly (a ramp begun at t ends later).
        let settle_at = t + 1e-9 * t.abs().max(1.0);
        for r in [&mut self.omega, &mut self.flow, &mut self.wob_set] {
            r.settle(settle_at);
        }
        if let Hook::Hold(r) | Hook::Free(r) = &mut self.hook {
            r.settle(settle_at);
        }
        first..self.next_entry
    }

    /// Adds an entry not yet due (a live run's) in its place by time among the entries
    /// still to come, with its breakpoints; returns its index.
    pub fn insert_entry(&mut self, e: ScheduleEntry) -> usize {
        let k = self.next_entry
            + self.schedule[self.next_entry..]
                .iter()
                .take_while(|o| o.at_s <= e.at_s)
                .count();
        let mut points = vec![e.at_s];
        if e.ramp_s > 0.0 {
            points.push(e.at_s + e.ramp_s);
        }
        self.schedule.insert(k, e);
        let mut pending = self.breakpoints[self.next_breakpoint..].to_vec();
        pending.extend(points);
        pending.sort_by(f64::total_cmp);
        pending.dedup();
        self.breakpoints.truncate(self.next_breakpoint);
        self.breakpoints.extend(pending);
        k
    }

    /// Schedule entry k.
    pub fn entry(&self, k: usize) -> &ScheduleEntry {
        &self.schedule[k]
    }

    /// Event function of the next layer: the depth (or time) still to go, positive until
    /// the bit enters it.
    #[inline]
    pub fn time_to_layer(&self, t: f64, drilled: f64) -> f64 {
        match self.layer_starts.get(self.layer + 1) {
            Some(LayerStart::Depth(d)) => d - (self.start_depth_m + drilled),
            Some(LayerStart::Time(ts)) => ts - t,
            _ => 1.0,
        }
    }

    /// The static WOB the hook position sets while it is held (N).
    pub fn static_wob(&self, position: f64) -> f64 {
        (self.hook_stiffness * (position - self.hook_zero_wob)).max(0.0)
    }
}
