//! The paper's bit–rock law (`rock.law = "yigit-christoforou"`), Eqs. 3–10 after Yigit &
//! Christoforou: velocity-weakening friction and a cutting torque from the depth of cut of
//! an empirical rate of penetration, with the Karnopp-type stick state of SPEC §4. All
//! torques in N m, speeds in rad/s, forces in N.

use super::fit::{FitParameter, Fittable};
use super::{BitLaw, Tob};
use serde::Serialize;

/// Parameters of the paper's bit–rock law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct YigitChristoforou {
    /// Bit radius r_b (m).
    pub radius: f64,
    /// μ_0 of Eq. 8.
    pub mu0: f64,
    /// α of Eq. 8.
    pub alpha: f64,
    /// β of Eq. 8.
    pub beta: f64,
    /// γ of Eq. 8.
    pub gamma: f64,
    /// ν of Eq. 8.
    pub nu: f64,
    /// Cutting coefficient ξ of Eq. 7.
    pub xi: f64,
    /// C_1, C_2 of Eq. 10 (C_2 < 0).
    pub c1: f64,
    /// C_2 of Eq. 10 (m/s, < 0).
    pub c2: f64,
    /// Threshold force W_fs (N): cutting only above it.
    pub threshold_force: f64,
    /// ω_stick (rad/s): the least half-width of the stick band.
    pub omega_stick: f64,
}

impl YigitChristoforou {
    /// Friction coefficient μ(ω) of Eq. 8; odd in ω.
    pub fn mu(&self, w: f64) -> f64 {
        // γ = 1 (the paper's value) avoids a powf in the integration loop.
        let p = if self.gamma == 1.0 {
            w * w
        } else {
            w.abs().powf(2.0 * self.gamma)
        };
        self.mu0 * (w.tanh() + self.alpha * w / (1.0 + self.beta * p) + self.nu * w)
    }

    /// ω_peak = 4 (C_2 / (C_1 WOB))², the speed of the cutting-torque peak; 0 without cutting.
    pub fn omega_peak(&self, wob: f64) -> f64 {
        if wob > self.threshold_force {
            let r = self.c2 / (self.c1 * wob);
            4.0 * r * r
        } else {
            0.0
        }
    }
}

/// μ₀ and α by their scenario names, in the projection the estimator has always used.
const FIT: &[FitParameter] = &[
    FitParameter {
        name: "rock.friction_mu0",
        default_fit: true,
        range: (0.005, 0.5),
    },
    FitParameter {
        name: "rock.friction_alpha",
        default_fit: true,
        range: (0.0, 20.0),
    },
];

impl YigitChristoforou {
    /// The friction torque's regressors φ at WOB `wob` and bit speed `w`: the friction part
    /// of the sliding law is φᵀ θ, θ = (μ₀, μ₀ α), exactly (β, γ, ν and the radius known).
    pub fn friction_regressors(&self, wob: f64, w: f64) -> [f64; 2] {
        let p = if self.gamma == 1.0 {
            w * w
        } else {
            w.abs().powf(2.0 * self.gamma)
        };
        let k = wob * self.radius;
        [k * (w.tanh() + self.nu * w), k * w / (1.0 + self.beta * p)]
    }

    /// Whether the fit of `indices` is the linear one in θ = (μ₀, μ₀ α) (μ₀ then α).
    pub fn is_linear_fit(indices: &[usize]) -> bool {
        indices == [0, 1]
    }
}

impl Fittable for YigitChristoforou {
    const FIT_PARAMETERS: &'static [FitParameter] = FIT;
    fn fit_parameter(&self, i: usize) -> f64 {
        match i {
            0 => self.mu0,
            1 => self.alpha,
            _ => f64::NAN,
        }
    }
    fn set_fit_parameter(&mut self, i: usize, value: f64) {
        match i {
            0 => self.mu0 = value,
            1 => self.alpha = value,
            _ => {}
        }
    }
}

impl BitLaw for YigitChristoforou {
    fn radius(&self) -> f64 {
        self.radius
    }

    fn threshold_force(&self) -> f64 {
        self.threshold_force
    }

    /// Rate of penetration of Eq. 10 (m/s), clamped at 0; zero unless ω > 0 and WOB > W_fs.
    fn rop(&self, wob: f64, w: f64) -> f64 {
        if w > 0.0 && wob > self.threshold_force {
            (self.c1 * wob * w.sqrt() + self.c2).max(0.0)
        } else {
            0.0
        }
    }

    /// Depth of cut per revolution, Eq. 9 (m).
    fn depth_of_cut(&self, wob: f64, w: f64) -> f64 {
        if w > 0.0 {
            2.0 * std::f64::consts::PI * self.rop(wob, w) / w
        } else {
            0.0
        }
    }

    /// Sliding law (Eqs. 3, 5–7) at bit speed ω ≠ 0.
    fn sliding(&self, wob: f64, w: f64) -> Tob {
        let friction = wob * self.radius * self.mu(w);
        let cutting = if w > 0.0 && wob > self.threshold_force {
            wob * self.radius * self.xi * (self.depth_of_cut(wob, w) / self.radius).sqrt()
        } else {
            0.0
        };
        Tob {
            total: friction + cutting,
            friction,
            cutting,
        }
    }

    /// Half-width of the stick band, ω_band = max(ω_stick, ω_peak).
    fn band(&self, wob: f64) -> f64 {
        self.omega_stick.max(self.omega_peak(wob))
    }

    /// Torque the rock can hold a stuck bit against, in the direction of `t_str`:
    /// forward, the maximum of the sliding law over 0 < ω ≤ ω_band; backward |TOB_f(−ω_band)|.
    fn capacity(&self, wob: f64, t_str: f64) -> f64 {
        if wob <= 0.0 {
            return 0.0;
        }
        let band = self.band(wob);
        if t_str < 0.0 {
            return self.sliding(wob, -band).total.abs();
        }
        // Cutting starts where ROP leaves zero; the sum is unimodal on [ω₀, band].
        let w0 = if wob > self.threshold_force {
            (self.c2 / (self.c1 * wob)).powi(2).min(band)
        } else {
            0.0
        };
        let f = |w: f64| self.sliding(wob, w).total;
        let (mut a, mut b) = (w0.max(1e-12), band);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (f(c), f(d));
        for _ in 0..60 {
            if fc > fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = f(d);
            }
            // The maximum's value converges quadratically in the bracket width: 1e-4 of
            // the band leaves a relative error of about 1e-8.
            if b - a < 1e-4 * band {
                break;
            }
        }
        fc.max(fd).max(f(band))
    }
}
