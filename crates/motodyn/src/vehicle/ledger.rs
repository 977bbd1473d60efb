//! The energy ledger: one named table of the energy entries (`docs/model.md` §Energy
//! ledger). A vehicle's ledger holds the entries of the components it has, each integrated
//! as a quadrature state, so the balance `source = Δstored + Σ losses` is closed by
//! construction and checked by the tests.

use super::hubs;

/// Declares the fixed entries once — variant, stable name, meaning — in ledger order, and
/// derives from that one table the enum, [`FIXED`], [`Entry::name`], [`Entry::meaning`] and
/// [`Entry::slot`]; the hub components' entries ([`Entry::Hub`]) follow them.
macro_rules! ledger_entries {
    ($( $(#[$doc:meta])* $variant:ident => $name:literal, $meaning:literal; )*) => {
        /// One entry of the ledger.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Entry {
            $( $(#[$doc])* $variant, )*
            /// The losses of hub component `k` of the registry (`vehicle/hubs.rs`),
            /// `∫n·Σ T·ω dt`.
            Hub(u8),
        }

        /// The positions of the fixed entries.
        #[derive(Clone, Copy)]
        enum Position { $( $variant, )* }

        /// The entries that are not hub components, in ledger order.
        const FIXED: [Entry; [$(stringify!($variant)),*].len()] = [$( Entry::$variant ),*];

        impl Entry {
            /// Stable name (summary keys are `<name>_j`).
            pub fn name(self) -> &'static str {
                match self {
                    $( Entry::$variant => $name, )*
                    Entry::Hub(k) => hubs::ENTRIES[k as usize].0,
                }
            }

            /// What it means, for generated documentation.
            pub fn meaning(self) -> &'static str {
                match self {
                    $( Entry::$variant => $meaning, )*
                    Entry::Hub(k) => hubs::ENTRIES[k as usize].1,
                }
            }

            /// Position in [`Entry::ALL`].
            #[inline]
            pub const fn slot(self) -> usize {
                match self {
                    $( Entry::$variant => Position::$variant as usize, )*
                    Entry::Hub(k) => FIXED.len() + k as usize,
                }
            }
        }
    };
}

ledger_entries! {
    /// Energy delivered by the source: engine shaft work or battery chemical energy.
    Source => "source",
        "energy delivered by the source (engine shaft work, or battery chemical energy V(x)·ib)";
    /// Aerodynamic drag work.
    Drag => "drag",
        "aerodynamic drag work ∫Fd·vx dt";
    /// Work against the grade (potential energy gained).
    Grade => "grade",
        "work against the grade ∫m·g·sin β·vx dt (potential energy gained)";
    /// Tire slip losses `∫ n·Fx·(r·ω − vx) dt`.
    TireSlip => "tire_slip",
        "tire slip losses ∫n·Σ Fx·(r·ω − vx) dt";
    /// Torque-converter losses.
    Converter => "converter",
        "torque-converter losses ∫(TI·ωe − TT·ωT) dt";
    /// Damper losses.
    Damper => "damper",
        "damper losses ∫TD·Δω dt";
    /// Gear-efficiency losses.
    Gear => "gear",
        "gear-efficiency losses";
    /// Rolling-resistance losses.
    RollingResistance => "rolling_resistance",
        "rolling-resistance losses ∫n·Σ Tr·ω dt";
    /// Work displacing the loose layer on the road (water film, snow).
    Contaminant => "contaminant",
        "work displacing the loose layer on the road (water film, snow) ∫n·Σ Tc·ω dt";
    /// Resistive (battery, bridge, armature) and motor friction losses.
    ElectricalAndFriction => "electrical_and_friction",
        "battery, H-bridge and armature resistance and motor viscous friction losses";
    /// Friction-brake losses.
    Brakes => "brakes",
        "friction-brake losses ∫n·Σ Tb·ω dt";
    /// Engine friction and pumping losses.
    EngineFriction => "engine_friction",
        "engine friction and pumping losses ∫Tf·ωe dt (the source is then the indicated work ∫u·Tmax·window·ωe dt)";
    /// Chain (final-drive efficiency) losses.
    Chain => "chain",
        "chain losses ∫(TD·ωD − Tr·ωr) dt (final-drive efficiency)";
    /// Clutch slip losses.
    Clutch => "clutch",
        "clutch slip losses ∫T·(ωe − ωh) dt";
    /// Battery internal-resistance losses (PMSM drive).
    Battery => "battery",
        "battery internal-resistance losses ∫Rb·ib² dt (PMSM drive)";
    /// Inverter conduction losses (PMSM drive).
    Inverter => "inverter",
        "inverter conduction losses ∫Rinv·(iq² + id²) dt (PMSM drive)";
    /// Machine copper and iron losses (PMSM drive).
    Motor => "motor",
        "machine copper and iron losses ∫(Rs·(iq² + id²) + Pfe) dt (PMSM drive)";
    /// Energy returned to the battery by regeneration — a part of the source entry (which is
    /// net), not a loss.
    Regenerated => "regenerated",
        "energy returned to the battery ∫max(−V(x)·ib, 0) dt: part of the (net) source entry, not a loss";
    /// Chemical energy of the fuel burnt `∫ṁ·LHV dt` — upstream of the source (the engine's
    /// work), not a term of the balance.
    Fuel => "fuel",
        "chemical energy of the fuel burnt ∫ṁ·LHV dt (ICEM with a fuel model): upstream of the source, not a term of the balance";
    /// Work the driveline delivers at the wheel hubs `∫(Tf·ωf + Tr·ωr) dt` (drive cycles): a
    /// flow inside the vehicle, not a term of the balance.
    WheelHub => "wheel_hub",
        "work the driveline delivers at the wheel hubs ∫(Tf·ωf + Tr·ωr) dt (drive cycles): a flow, not a term of the balance";
    /// Tractive work at the contact patches `∫n·(Fxf + Fxr)·vx dt` (drive cycles): a flow, not
    /// a term of the balance.
    Traction => "traction",
        "tractive work at the contact patches ∫n·(Fxf + Fxr)·vx dt (drive cycles): a flow, not a term of the balance";
}

impl Entry {
    /// Every entry, in ledger order: the fixed entries, then one per registered hub component.
    #[allow(clippy::absurd_extreme_comparisons)] // the registry may be empty
    pub const ALL: [Entry; FIXED.len() + hubs::COUNT] = {
        let mut all = [Entry::Source; FIXED.len() + hubs::COUNT];
        let mut i = 0;
        while i < FIXED.len() {
            all[i] = FIXED[i];
            i += 1;
        }
        let mut k = 0;
        while k < hubs::COUNT {
            all[FIXED.len() + k] = Entry::Hub(k as u8);
            k += 1;
        }
        all
    };

    /// Whether the entry is a loss (or work done on the surroundings) that closes the balance
    /// `source = Δstored + Σ losses`; the source and the regenerated share of it are not.
    #[inline]
    pub const fn is_loss(self) -> bool {
        !matches!(
            self,
            Entry::Source | Entry::Regenerated | Entry::Fuel | Entry::WheelHub | Entry::Traction
        )
    }
}

/// The entries a vehicle has, in ledger order, with their quadrature state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ledger {
    entries: [Entry; Entry::ALL.len()],
    len: usize,
    /// State index of each entry (by [`Entry::slot`]), if present.
    state: [Option<usize>; Entry::ALL.len()],
    /// The state of the first entry (the others follow it in ledger order).
    first: usize,
}

impl Ledger {
    /// A ledger of `present` entries (kept in ledger order) whose states start at `first`.
    pub fn new(present: &[Entry], first: usize) -> Self {
        let mut l = Self {
            entries: [Entry::Source; Entry::ALL.len()],
            len: 0,
            state: [None; Entry::ALL.len()],
            first,
        };
        for e in Entry::ALL {
            if present.contains(&e) {
                l.entries[l.len] = e;
                l.state[e.slot()] = Some(first + l.len);
                l.len += 1;
            }
        }
        l
    }

    /// The entries present.
    pub fn entries(&self) -> &[Entry] {
        &self.entries[..self.len]
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it has no entry.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// State index of `e`, if present.
    #[inline]
    pub fn state(&self, e: Entry) -> Option<usize> {
        self.state[e.slot()]
    }

    /// Each entry's energy in state `y`, by slot (0 for an absent entry): the entries'
    /// states are consecutive from the first, so this is one copy per entry without a
    /// lookup (it runs at every accepted step).
    #[inline]
    pub fn energies(&self, y: &[f64]) -> [f64; Entry::ALL.len()] {
        let mut energy = [0.0; Entry::ALL.len()];
        for (e, &v) in self.entries().iter().zip(&y[self.first..]) {
            energy[e.slot()] = v;
        }
        energy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ledger of three entries from state 7: each entry's energy is its own state's value
    /// in its own slot, every other slot 0, whatever order the entries were given in.
    #[test]
    fn the_energies_are_read_from_the_entries_states() {
        let l = Ledger::new(&[Entry::Brakes, Entry::Source, Entry::Hub(0)], 7);
        let y: Vec<f64> = (0..12).map(|i| 100.0 + i as f64).collect();
        let e = l.energies(&y);
        for entry in Entry::ALL {
            let want = match l.state(entry) {
                Some(i) => y[i],
                None => 0.0,
            };
            assert_eq!(e[entry.slot()], want, "{entry:?}");
        }
        // ledger order: the source first, its state the first one
        assert_eq!(e[Entry::Source.slot()], 107.0);
        assert_eq!(e[Entry::Brakes.slot()], 108.0);
        assert_eq!(e[Entry::Hub(0).slot()], 109.0);
        assert_eq!(e.iter().filter(|&&v| v != 0.0).count(), 3);
    }
}
