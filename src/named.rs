//! The names of the library's choices (solver, selection, metric, conventions, how files are
//! read) as the command line spells them: one list per choice, so that a front end offers
//! exactly these and turns a name back into the choice without a mirror type of its own.

use crate::detect::Mode;
use crate::export::Format as ExportFormat;
use crate::motion::Side;
use crate::pose::{AngleUnit, EyeConvention, Format, HandConvention, QuatOrder, Setup};
use crate::select::{Method, Metric};
use crate::solve::Solver;

/// A choice with a name for each of its values.
pub trait Named: Copy + Send + Sync + 'static {
    /// Every value, in the order they are offered.
    const CHOICES: &'static [Self];

    /// The value's name.
    fn name(self) -> &'static str;

    /// The value of a name, `None` when no value has it.
    fn from_name(name: &str) -> Option<Self> {
        Self::CHOICES.iter().copied().find(|c| c.name() == name)
    }
}

/// Choices whose names are their own `name()`.
macro_rules! named_by_method {
    ($($t:ty: $all:expr),+ $(,)?) => {$(
        impl Named for $t {
            const CHOICES: &'static [Self] = $all;
            fn name(self) -> &'static str {
                <$t>::name(self)
            }
        }
    )+};
}

named_by_method! {
    Method: &Method::ALL,
    Solver: &Solver::ALL,
    Format: &Format::ALL,
    Metric: &[Metric::Hemisphere, Metric::Axial],
    HandConvention: &[HandConvention::BaseFromGripper, HandConvention::GripperFromBase],
    EyeConvention: &[EyeConvention::CameraFromTarget, EyeConvention::TargetFromCamera],
    Setup: &[Setup::EyeInHand, Setup::EyeToHand],
    ExportFormat: &ExportFormat::ALL,
}

/// Choices named only here.
macro_rules! named {
    ($($t:ty { $($v:path => $n:literal),+ $(,)? }),+ $(,)?) => {$(
        impl Named for $t {
            const CHOICES: &'static [Self] = &[$($v),+];
            fn name(self) -> &'static str {
                match self {
                    $($v => $n),+
                }
            }
        }
    )+};
}

named! {
    Side { Side::Eye => "eye", Side::Hand => "hand" },
    Mode { Mode::Auto => "auto", Mode::Given => "given" },
    QuatOrder { QuatOrder::Xyzw => "xyzw", QuatOrder::Wxyz => "wxyz" },
    AngleUnit { AngleUnit::Degrees => "deg", AngleUnit::Radians => "rad" },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trips<T: Named + PartialEq + std::fmt::Debug>(count: usize) {
        assert_eq!(T::CHOICES.len(), count);
        for &choice in T::CHOICES {
            assert_eq!(T::from_name(choice.name()), Some(choice));
        }
        assert_eq!(T::from_name("none of them"), None);
    }

    #[test]
    fn every_name_is_one_value() {
        round_trips::<Method>(Method::ALL.len());
        round_trips::<Solver>(Solver::ALL.len());
        round_trips::<Format>(Format::ALL.len());
        round_trips::<Metric>(2);
        round_trips::<HandConvention>(2);
        round_trips::<EyeConvention>(2);
        round_trips::<Setup>(2);
        round_trips::<Side>(2);
        round_trips::<Mode>(2);
        round_trips::<QuatOrder>(2);
        round_trips::<AngleUnit>(2);
        round_trips::<ExportFormat>(ExportFormat::ALL.len());
    }
}
