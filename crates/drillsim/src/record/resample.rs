//! A record's channels at the times a consumer asks for, from a stream of samples.
//!
//! The consumer's clock (the observer's updates, a recorded drive's table) rarely falls on
//! the record's samples: each channel is held from its last valid sample or, with
//! [`Fill::Linear`], interpolated towards the next sample when that sample has the channel.
//! Each value carries its age (time since the channel's last valid sample), so a gap in the
//! record is visible in the output and not silently bridged.

use super::{Fill, Mapping, Sample, CHANNELS};

/// The committed state of every channel: its last valid sample.
#[derive(Clone, Debug)]
pub struct Resampler {
    fill: [Fill; CHANNELS],
    /// Time and value of each channel's last valid sample (NaN time: none yet).
    last: [(f64, f64); CHANNELS],
    /// Each channel's rate between its last two valid samples (0 before the second): a
    /// derivative of the record's own samples, not of the held values a faster clock sees.
    rate: [f64; CHANNELS],
}

impl Resampler {
    /// A resampler with the mapping's fill per channel.
    pub fn new(mapping: &Mapping) -> Self {
        let mut fill = [Fill::Hold; CHANNELS];
        for c in &mapping.channels {
            fill[c.channel.index()] = c.fill;
        }
        Resampler {
            fill,
            last: [(f64::NAN, f64::NAN); CHANNELS],
            rate: [0.0; CHANNELS],
        }
    }

    /// Takes sample `s` as the latest: every later query is at or after its time.
    pub fn commit(&mut self, s: &Sample) {
        for (k, v) in s.values.iter().enumerate() {
            if !v.is_nan() {
                let (t0, v0) = self.last[k];
                if !t0.is_nan() && s.t > t0 {
                    self.rate[k] = (v - v0) / (s.t - t0);
                }
                self.last[k] = (s.t, *v);
            }
        }
    }

    /// Channel k's rate between its last two valid samples (per second).
    #[inline]
    pub fn rate(&self, k: usize) -> f64 {
        self.rate[k]
    }

    /// Channel k at time t (after the committed samples, before `ahead`, the next one if it
    /// is known): its value and age (s). NaN and infinite age where it has no sample yet.
    #[inline]
    pub fn at(&self, k: usize, t: f64, ahead: Option<&Sample>) -> (f64, f64) {
        let (t0, v0) = self.last[k];
        if t0.is_nan() {
            return (f64::NAN, f64::INFINITY);
        }
        let age = (t - t0).max(0.0);
        if self.fill[k] == Fill::Linear {
            if let Some(s) = ahead {
                let v1 = s.values[k];
                if !v1.is_nan() && s.t > t0 {
                    let f = ((t - t0) / (s.t - t0)).clamp(0.0, 1.0);
                    return (v0 + f * (v1 - v0), age);
                }
            }
        }
        (v0, age)
    }

    /// Whether channel k has had a valid sample.
    pub fn has(&self, k: usize) -> bool {
        !self.last[k].0.is_nan()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::RecordChannel;

    #[test]
    fn holds_interpolates_and_ages() {
        let m = Mapping::parse(&["table_speed=a:rad/s", "hook_load=b:N:linear"]).unwrap();
        let (w, h) = (
            RecordChannel::TableSpeed.index(),
            RecordChannel::HookLoad.index(),
        );
        let mut r = Resampler::new(&m);
        let mut s0 = Sample::empty(0.0);
        s0.values[w] = 1.0;
        s0.values[h] = 10.0;
        let mut s1 = Sample::empty(1.0);
        s1.values[w] = 3.0;
        s1.values[h] = 20.0;
        assert!(r.at(w, 0.0, Some(&s0)).0.is_nan());
        r.commit(&s0);
        assert_eq!(r.at(w, 0.25, Some(&s1)), (1.0, 0.25));
        assert_eq!(r.at(h, 0.25, Some(&s1)), (12.5, 0.25));
        // A missing value ahead: held, and its age grows.
        let mut s2 = Sample::empty(2.0);
        s2.values[w] = 4.0;
        r.commit(&s1);
        assert_eq!(r.rate(w), 2.0);
        assert_eq!(r.at(h, 1.5, Some(&s2)), (20.0, 0.5));
        r.commit(&s2);
        assert_eq!(r.at(h, 2.5, None), (20.0, 1.5));
        assert_eq!(r.at(w, 2.5, None), (4.0, 0.5));
    }
}
