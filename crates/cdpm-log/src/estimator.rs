//! What `cdpm fuse` can run per sample: one of the solver's methods on each sample alone, or
//! the tracking filter or smoother across samples (docs/tracking.md).

use cdpm_core::Method;

/// An estimator of `--estimators`, in the order of the outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Estimator {
    /// Each sample solved on its own by this method (`lengths`, `angles`, `fusion`).
    Solve(Method),
    /// `cdpm_core::Filter` run causally through the log (the fusion's measurements).
    Filter,
    /// `DynRobot::smooth`: the filter, then the backward pass over the whole log.
    Smoother,
}

impl Estimator {
    /// Every estimator, in the output order.
    pub const ALL: [Estimator; 5] = [
        Estimator::Solve(Method::Lengths),
        Estimator::Solve(Method::Angles),
        Estimator::Solve(Method::Fusion),
        Estimator::Filter,
        Estimator::Smoother,
    ];

    /// The solver estimators (the default of `--estimators`).
    pub const SOLVERS: [Estimator; 3] = [
        Estimator::Solve(Method::Lengths),
        Estimator::Solve(Method::Angles),
        Estimator::Solve(Method::Fusion),
    ];

    /// Lower-case name: topics `/cdpm/<name>`, CSV columns, reports.
    pub const fn name(self) -> &'static str {
        match self {
            Estimator::Solve(m) => m.name(),
            Estimator::Filter => "filter",
            Estimator::Smoother => "smoother",
        }
    }

    /// The solver method of a per-sample estimator.
    pub const fn method(self) -> Option<Method> {
        match self {
            Estimator::Solve(m) => Some(m),
            Estimator::Filter | Estimator::Smoother => None,
        }
    }

    /// Whether it estimates a twist too (the filter and smoother).
    pub const fn is_tracking(self) -> bool {
        self.method().is_none()
    }

    /// Position in [`Estimator::ALL`].
    pub fn index(self) -> usize {
        Estimator::ALL
            .iter()
            .position(|&e| e == self)
            .expect("ALL lists every estimator")
    }

    /// Position of the name in alphabetical order (the diagnostics message's keys).
    pub(crate) fn name_rank(self) -> usize {
        Estimator::ALL
            .iter()
            .filter(|e| e.name() < self.name())
            .count()
    }

    /// The estimator of a name.
    pub fn from_name(name: &str) -> Option<Estimator> {
        Estimator::ALL.into_iter().find(|e| e.name() == name)
    }
}

impl From<Method> for Estimator {
    fn from(m: Method) -> Self {
        Estimator::Solve(m)
    }
}

impl serde::Serialize for Estimator {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// Parses an estimator name for clap (`lengths`, `angles`, `fusion`, `filter`, `smoother`).
pub(crate) fn estimator_parser() -> impl clap::builder::TypedValueParser<Value = Estimator> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(Estimator::ALL.map(Estimator::name))
        .map(|s| Estimator::from_name(&s).expect("clap accepts only these names"))
}

/// `cdpm live`'s `--estimators` values: the solvers and the filter (the smoother needs the
/// whole log).
pub fn live_estimator_parser() -> impl clap::builder::TypedValueParser<Value = Estimator> {
    use clap::builder::TypedValueParser;
    let live = Estimator::ALL.map(|e| (e != Estimator::Smoother).then(|| e.name()));
    clap::builder::PossibleValuesParser::new(live.into_iter().flatten())
        .map(|s| Estimator::from_name(&s).expect("clap accepts only these names"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_and_ranked() {
        let mut ranks: Vec<usize> = Estimator::ALL.iter().map(|e| e.name_rank()).collect();
        ranks.sort();
        assert_eq!(ranks, [0, 1, 2, 3, 4]);
        for e in Estimator::ALL {
            assert_eq!(Estimator::from_name(e.name()), Some(e));
            assert_eq!(Estimator::ALL[e.index()], e);
        }
        assert_eq!(Estimator::Solve(Method::Angles).name_rank(), 0);
        assert_eq!(Estimator::Smoother.name_rank(), 4);
    }
}
