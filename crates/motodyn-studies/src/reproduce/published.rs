//! The study's published numbers, typed in once (the paper's results as fixed by
//! `shared/spec/model.md` §6, and the one printed input the findings discuss). Everything
//! else — the comparison table, the findings' prose, the figures — reads them from here.

/// One of the paper's four cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PaperCase {
    /// Internal-combustion motorcycle, dry road.
    IcemDry,
    /// Internal-combustion motorcycle, wet road.
    IcemWet,
    /// Electric motorcycle, dry road.
    EmDry,
    /// Electric motorcycle, wet road.
    EmWet,
}

impl PaperCase {
    /// The four cases, in the paper's order.
    pub const ALL: [PaperCase; 4] = [
        PaperCase::IcemDry,
        PaperCase::IcemWet,
        PaperCase::EmDry,
        PaperCase::EmWet,
    ];

    /// Display name, e.g. "ICEM dry".
    pub fn name(self) -> &'static str {
        match self {
            PaperCase::IcemDry => "ICEM dry",
            PaperCase::IcemWet => "ICEM wet",
            PaperCase::EmDry => "EM dry",
            PaperCase::EmWet => "EM wet",
        }
    }

    /// The preset that models it.
    pub fn preset(self) -> &'static str {
        match self {
            PaperCase::IcemDry | PaperCase::IcemWet => "paper-icem",
            PaperCase::EmDry | PaperCase::EmWet => "paper-em",
        }
    }

    /// Its road surface.
    pub fn surface(self) -> &'static str {
        match self {
            PaperCase::IcemDry | PaperCase::EmDry => "dry",
            PaperCase::IcemWet | PaperCase::EmWet => "wet",
        }
    }
}

/// A quantity the paper reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Speed at the end of the 20 s run, km/h.
    SpeedAt20s,
    /// Front slip ratio at 20 s.
    FinalSlipFront,
    /// Rear slip ratio at 20 s.
    FinalSlipRear,
    /// Front slip ratio at t = 0.
    InitialSlipFront,
    /// Rear slip ratio at t = 0.
    InitialSlipRear,
    /// Largest front slip ratio (with its time).
    PeakSlipFront,
    /// Largest rear slip ratio (with its time).
    PeakSlipRear,
}

impl Quantity {
    /// Display label.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::SpeedAt20s => "speed at 20 s (km/h)",
            Quantity::FinalSlipFront => "final slip front",
            Quantity::FinalSlipRear => "final slip rear",
            Quantity::InitialSlipFront => "initial slip front",
            Quantity::InitialSlipRear => "initial slip rear",
            Quantity::PeakSlipFront => "peak slip front",
            Quantity::PeakSlipRear => "peak slip rear",
        }
    }
}

/// One published number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Published {
    /// Case.
    pub case: PaperCase,
    /// Quantity.
    pub quantity: Quantity,
    /// Value.
    pub value: f64,
    /// Time it refers to, s (peaks and initial values).
    pub time_s: Option<f64>,
}

const fn p(case: PaperCase, quantity: Quantity, value: f64, time_s: Option<f64>) -> Published {
    Published {
        case,
        quantity,
        value,
        time_s,
    }
}

use PaperCase::*;
use Quantity::*;

/// Every number the paper publishes for its four cases (its results section; `docs/model.md` §18).
pub const PUBLISHED: [Published; 19] = [
    p(IcemDry, SpeedAt20s, 91.32, None),
    p(IcemDry, FinalSlipFront, 0.035, None),
    p(IcemDry, FinalSlipRear, 0.002, None),
    p(IcemDry, InitialSlipFront, 62.83, Some(0.0)),
    p(IcemDry, InitialSlipRear, 16.87, Some(0.0)),
    p(IcemWet, SpeedAt20s, 82.55, None),
    p(IcemWet, FinalSlipFront, 0.157, None),
    p(IcemWet, FinalSlipRear, 0.072, None),
    p(IcemWet, InitialSlipFront, 62.83, Some(0.0)),
    p(IcemWet, InitialSlipRear, 21.07, Some(0.0)),
    p(EmDry, SpeedAt20s, 74.77, None),
    p(EmDry, FinalSlipFront, 0.058, None),
    p(EmDry, FinalSlipRear, 0.00167, None),
    p(EmDry, PeakSlipFront, 0.27, Some(0.02)),
    p(EmWet, SpeedAt20s, 64.96, None),
    p(EmWet, FinalSlipFront, 0.304, None),
    p(EmWet, FinalSlipRear, 0.2, None),
    p(EmWet, PeakSlipFront, 3.93, Some(0.035)),
    p(EmWet, PeakSlipRear, 0.64, Some(1.23)),
];

/// The motor constant the paper prints, 7.2e-5 V/rpm (the spec replaces it by a
/// traction-sized default; the findings discuss why).
pub const PRINTED_MOTOR_CONSTANT_V_PER_RPM: f64 = 7.2e-5;

/// The published entry of `case` and `quantity`.
///
/// # Panics
/// If the paper does not publish it (a programming error: the callers name published pairs).
pub fn entry(case: PaperCase, quantity: Quantity) -> Published {
    *PUBLISHED
        .iter()
        .find(|e| e.case == case && e.quantity == quantity)
        .unwrap_or_else(|| {
            panic!(
                "the paper publishes no {} for {}",
                quantity.label(),
                case.name()
            )
        })
}

/// The published value of `case` and `quantity`.
pub fn value(case: PaperCase, quantity: Quantity) -> f64 {
    entry(case, quantity).value
}

/// The time of a published value (peaks and initial values).
pub fn time(case: PaperCase, quantity: Quantity) -> Option<f64> {
    entry(case, quantity).time_s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_published_number_is_typed_once() {
        for (i, a) in PUBLISHED.iter().enumerate() {
            for b in &PUBLISHED[i + 1..] {
                assert!(
                    !(a.case == b.case && a.quantity == b.quantity),
                    "{} {} is listed twice",
                    a.case.name(),
                    a.quantity.label()
                );
            }
        }
        assert_eq!(value(PaperCase::IcemWet, Quantity::SpeedAt20s), 82.55);
        assert_eq!(time(PaperCase::EmWet, Quantity::PeakSlipRear), Some(1.23));
    }
}
