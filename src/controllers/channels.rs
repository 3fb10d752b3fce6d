//! Measurement channels: each sampled at its own rate and held between samples
//! (zero-order hold), each with seeded Gaussian noise drawn per sample.

use super::{Measurements, Noise};
use crate::scenario::{Channel, Measurement};

/// The state of the eight channels of `scenario::CHANNELS`.
#[derive(Clone, Debug)]
pub struct Channels {
    spec: [Channel; 8],
    period: [Option<f64>; 8],
    next: [f64; 8],
    held: [f64; 8],
    started: bool,
    any_sampled: bool,
    noise: Noise,
}

/// The period of a rate; none for 0 (continuous).
pub(crate) fn period(rate_hz: f64) -> Option<f64> {
    (rate_hz > 0.0).then(|| 1.0 / rate_hz)
}

impl Channels {
    pub fn new(m: &Measurement) -> Self {
        let spec = m.channels();
        Channels {
            spec,
            period: spec.map(|c| period(c.sample_rate_hz)),
            next: [0.0; 8],
            held: [0.0; 8],
            started: false,
            any_sampled: spec.iter().any(|c| c.sample_rate_hz > 0.0),
            noise: Noise::new(m.seed),
        }
    }

    /// What a drive sees of the live measurements `raw`: each sampled channel at its held
    /// value (all of them are sampled at the first call).
    #[inline]
    pub fn view(&mut self, raw: Measurements) -> Measurements {
        let mut m = raw;
        if self.any_sampled {
            if !self.started {
                self.sample(&raw, true);
            }
            for k in 0..8 {
                if self.period[k].is_some() {
                    m.set_channel(k, self.held[k]);
                }
            }
        }
        m
    }

    /// Samples the channels that are due at `raw.t` (or all of them), with their noise.
    pub fn sample(&mut self, raw: &Measurements, all: bool) {
        let t = raw.t;
        for k in 0..8 {
            if let Some(p) = self.period[k] {
                if all || self.next[k] <= t * (1.0 + 1e-12) + 1e-12 {
                    self.held[k] = raw.channel(k) + self.noise.sample(self.spec[k].noise);
                    self.next[k] = t + p;
                }
            }
        }
        self.started = true;
    }

    /// Noise on the continuous channels, for a sampled drive's update.
    pub fn add_noise_to_continuous(&mut self, m: &mut Measurements) {
        for k in 0..8 {
            if self.period[k].is_none() {
                m.set_channel(k, m.channel(k) + self.noise.sample(self.spec[k].noise));
            }
        }
    }

    /// Event function: time to the next channel sample (positive until it is due).
    pub fn time_to_next(&self, t: f64) -> f64 {
        if !self.started {
            return 1.0;
        }
        (0..8)
            .filter_map(|k| self.period[k].map(|_| self.next[k] - t))
            .fold(1.0, f64::min)
    }
}
