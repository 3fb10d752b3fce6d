//! A law's fittable parameters, by name: what the observer's estimator and Kalman baseline
//! fit (docs/observer.md, "The fit by name"). A law names the parameters whose values the
//! pairs (TOB, ω, WOB) of a slipping bit can determine, by their scenario field names
//! (`rock.friction_mu0`), marks the set fitted by default, and gets and sets them by
//! index into that list: names are resolved once, when the observer is built, so a
//! per-sample update never compares strings.
//!
//! A law without named parameters (a user's law) is observed at its given parameters and
//! fits nothing.

/// One fittable parameter of a law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitParameter {
    /// Its scenario field name (`rock.…`): the name a fit list and the scores use.
    pub name: &'static str,
    /// Whether the observer fits it when `observer.fit_parameters` is empty.
    pub default_fit: bool,
    /// The fit's projection: the estimate stays in [lo, hi].
    pub range: (f64, f64),
}

/// The most parameters one fit takes: the estimator's and filter's arrays are this long,
/// so that an update allocates nothing.
pub const MAX_FIT: usize = 4;

/// A law whose parameters the observer may fit by name.
pub trait Fittable {
    /// The fittable parameters, in a fixed order (the index of the calls below).
    fn fit_parameters(&self) -> &'static [FitParameter] {
        &[]
    }
    /// Parameter `i` of [`Self::fit_parameters`].
    fn fit_parameter(&self, _i: usize) -> f64 {
        f64::NAN
    }
    /// Sets parameter `i` of [`Self::fit_parameters`].
    fn set_fit_parameter(&mut self, _i: usize, _value: f64) {}

    /// The index of the parameter named `name`.
    fn fit_index(&self, name: &str) -> Option<usize> {
        self.fit_parameters().iter().position(|p| p.name == name)
    }
    /// The names of the default fit set.
    fn default_fit(&self) -> Vec<&'static str> {
        self.fit_parameters()
            .iter()
            .filter(|p| p.default_fit)
            .map(|p| p.name)
            .collect()
    }
}

/// The fit set an observer resolved from its names: indices into the law's
/// [`Fittable::fit_parameters`], in the order given.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FitSet {
    /// How many parameters are fitted.
    pub len: usize,
    /// Their indices (the first `len`).
    pub index: [usize; MAX_FIT],
}

impl FitSet {
    /// The fit set of `names` on `law`: an error names the bad name and the allowed ones.
    pub fn resolve<L: Fittable, S: AsRef<str>>(law: &L, names: &[S]) -> Result<Self, String> {
        let allowed = || {
            let all: Vec<&str> = law.fit_parameters().iter().map(|p| p.name).collect();
            if all.is_empty() {
                "the law names no fittable parameters".to_string()
            } else {
                format!("the law's fittable parameters are {}", all.join(", "))
            }
        };
        if names.len() > MAX_FIT {
            return Err(format!(
                "at most {MAX_FIT} parameters are fitted together ({})",
                allowed()
            ));
        }
        let mut set = FitSet::default();
        for (k, name) in names.iter().enumerate() {
            let name = name.as_ref();
            let Some(i) = law.fit_index(name) else {
                return Err(format!("\"{name}\" is not fittable: {}", allowed()));
            };
            if set.index[..k].contains(&i) {
                return Err(format!("\"{name}\" is listed twice"));
            }
            set.index[k] = i;
            set.len = k + 1;
        }
        Ok(set)
    }

    /// The indices of the fitted parameters.
    pub fn indices(&self) -> &[usize] {
        &self.index[..self.len]
    }
}
