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
    /// The fittable parameters, in a fixed order (the index of the calls below): the list
    /// the scenario's check reads by the law's name ([`super::LawName::fit_parameters`]).
    const FIT_PARAMETERS: &'static [FitParameter] = &[];

    /// The fittable parameters of this law (the enum [`super::BitRock`] answers for the
    /// law it holds).
    fn fit_parameters(&self) -> &'static [FitParameter] {
        Self::FIT_PARAMETERS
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
        default_names(self.fit_parameters())
    }
}

/// The names of the default fit set of the list `parameters`.
pub fn default_names(parameters: &[FitParameter]) -> Vec<&'static str> {
    parameters
        .iter()
        .filter(|p| p.default_fit)
        .map(|p| p.name)
        .collect()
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
        Self::resolve_in(law.fit_parameters(), names)
    }

    /// The fit set a scenario's `observer.fit_parameters` names among a law's `parameters`
    /// (empty: the law's default set).
    pub fn of_scenario<S: AsRef<str>>(
        parameters: &[FitParameter],
        names: &[S],
    ) -> Result<Self, String> {
        if names.is_empty() {
            Self::resolve_in(parameters, &default_names(parameters))
        } else {
            Self::resolve_in(parameters, names)
        }
    }

    /// The fit set of `names` among `parameters`.
    pub fn resolve_in<S: AsRef<str>>(
        parameters: &[FitParameter],
        names: &[S],
    ) -> Result<Self, String> {
        let allowed = || {
            let all: Vec<&str> = parameters.iter().map(|p| p.name).collect();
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
            let Some(i) = parameters.iter().position(|p| p.name == name) else {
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
