//! The rider: produces the commands (throttle, front and rear brake, drive connection) the
//! vehicle is evaluated with, `f(t, y, inputs)` (`docs/model.md` §Rider).
//!
//! A rider here is an open-loop schedule: phases that begin at a time or at a distance. Each
//! phase holds a throttle command, a brake level per wheel reached over a ramp, and whether
//! the drive is connected (clutch out) or not. The study's full-throttle run is one phase;
//! the emergency stop is one phase (drive disconnected, both brakes ramped to the lever
//! level) entered after the reaction time. Closed-loop riders (speed followers) will produce
//! the same [`Inputs`].

pub mod cycle;
pub mod look_ahead;

use crate::chassis::brakes::ManoeuvreParams;
pub use cycle::{Axis, Follower, FollowerParams, SpeedTrace};
pub use look_ahead::{LookAheadParams, RoutePlan};

/// What starts a phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// At this time, s.
    Time(f64),
    /// When the centre of gravity reaches this distance, m.
    Distance(f64),
    /// This long after the previous phase began, s (a reaction time).
    After(f64),
}

/// One phase of a schedule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// When it begins (the first phase begins at the start of the run, whatever this says).
    pub start: Trigger,
    /// Throttle command ∈ [0, 1] (ICEM throttle, EM PWM reference).
    pub throttle: f64,
    /// Front brake level ∈ [0, 1] (fraction of the brake's capacity).
    pub brake_front: f64,
    /// Rear brake level ∈ [0, 1].
    pub brake_rear: f64,
    /// Time over which the brake levels rise linearly from 0 to their values, s (0: at once).
    pub brake_ramp_s: f64,
    /// Whether the drive is connected to the wheels.
    pub drive_connected: bool,
    /// Time over which a lever clutch is let in as the phase begins, s (0: at once): its
    /// engagement rises from 0 to 1 as a smoothstep of the time since the phase's start
    /// (`docs/model.md` §6). Only with the drive connected; no effect without a lever clutch.
    pub clutch_release_s: f64,
    /// The gear the rider selects as the phase begins (1 = first; `None`: keeps the gear).
    /// A schedule that selects gears shifts only by them (the gearbox's own up/down
    /// schedule is off).
    pub gear: Option<u32>,
}

impl Phase {
    /// Throttle `u` held, brakes released, drive connected.
    pub fn throttle(start: Trigger, u: f64) -> Self {
        Self {
            start,
            throttle: u,
            brake_front: 0.0,
            brake_rear: 0.0,
            brake_ramp_s: 0.0,
            drive_connected: true,
            clutch_release_s: 0.0,
            gear: None,
        }
    }

    /// Throttle closed, drive disconnected, both brakes to `level` over `ramp_s`.
    pub fn brake(start: Trigger, level: f64, ramp_s: f64) -> Self {
        Self {
            start,
            throttle: 0.0,
            brake_front: level,
            brake_rear: level,
            brake_ramp_s: ramp_s,
            drive_connected: false,
            clutch_release_s: 0.0,
            gear: None,
        }
    }

    /// How long after the phase's start each of its input ramps ends (0: no such ramp): the
    /// brake ramp, and the lever let-in (which acts only with the drive connected). While a
    /// ramp runs the inputs depend on time, and each end is a kink in them.
    pub fn ramp_ends_s(&self) -> [f64; 2] {
        [
            self.brake_ramp_s,
            if self.drive_connected {
                self.clutch_release_s
            } else {
                0.0
            },
        ]
    }
}

/// The commands at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inputs {
    /// Throttle command ∈ [0, 1].
    pub throttle: f64,
    /// Front brake command ∈ [0, 1].
    pub brake_front: f64,
    /// Rear brake command ∈ [0, 1].
    pub brake_rear: f64,
    /// Drive connected.
    pub drive_connected: bool,
    /// The engagement the rider's clutch lever allows ∈ [0, 1]: 0 pulled (drive
    /// disconnected), 1 released; in between while it is let in (`Phase::clutch_release_s`).
    pub clutch_lever: f64,
}

/// The lever's engagement `s²·(3 − 2·s)`, s = (time since the phase began)/release time
/// clamped to [0, 1]: from 0 to 1 with zero rate at both ends (`docs/model.md` §6).
#[inline]
pub fn lever_release(since_start_s: f64, release_s: f64) -> f64 {
    if release_s <= 0.0 {
        return 1.0;
    }
    let s = (since_start_s / release_s).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// An open-loop rider: a schedule of phases, and optionally the speed at which the run ends
/// (a stop).
#[derive(Debug, Clone, PartialEq)]
pub struct Rider {
    phases: Vec<Phase>,
    /// End the run when the speed falls to this value, m/s (`None`: run to the end time).
    pub stop_below_m_s: Option<f64>,
    /// A speed follower in place of the schedule's throttle and brakes (`docs/model.md`
    /// §10.1); the schedule keeps one phase (drive connected).
    pub follower: Option<Follower>,
    /// End the run when the centre of gravity reaches this distance, m (`None`: run to the
    /// end time).
    pub end_at_m: Option<f64>,
    /// The phases the follower commands, from the first (`usize::MAX`: all); the later ones
    /// are the schedule's (the emergency stop after a surprise).
    pub follow_phases: usize,
    /// The obstacle the rider will be surprised by, if any.
    pub surprise: Option<Surprise>,
    /// Commanded from outside between integrations (co-simulation, [`Rider::commanded`]):
    /// the one phase's commands change with [`Rider::set_commands`], so the brake states
    /// exist from the start.
    pub commanded: bool,
    /// How far a commanded rider's clutch lever is pulled ∈ [0, 1] (0 released: the
    /// schedule's own engagement; 1 pulled: none), [`Rider::set_clutch`]. 0 for every other
    /// rider.
    clutch_pulled: f64,
    /// In a curve, the schedule's brakes are eased so that the rear tire keeps this share of
    /// its grip for the turn (`docs/model.md` §10; 0: the levels as scheduled, whatever the
    /// curve). The emergency stop's and a surprised rider's, from `manoeuvre.curve_grip_use`.
    pub curve_grip_use: f64,
}

/// An obstacle on the road that the look-ahead rider sees at his sight distance
/// (`docs/model.md` §10.2): he reacts, then makes an emergency stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surprise {
    /// Where the obstacle is, m along the route.
    pub obstacle_m: f64,
    /// Where the rider's centre of gravity is when he sees it, m (the obstacle less the sight
    /// distance).
    pub seen_at_m: f64,
    /// Reaction time, s.
    pub reaction_s: f64,
}

/// Why a schedule is not valid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RiderError(pub String);

impl std::fmt::Display for RiderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl Rider {
    /// The study's rider: throttle `u` from t = 0, for the whole run.
    pub fn full_throttle(u: f64) -> Self {
        Self::with_phases(vec![Phase::throttle(Trigger::Time(0.0), u)])
    }

    /// A rider who holds `phases` (checked by the caller), with nothing else: no follower,
    /// no terminal speed or distance, no surprise, no grip margin in curves.
    fn with_phases(phases: Vec<Phase>) -> Self {
        Self {
            phases,
            stop_below_m_s: None,
            follower: None,
            end_at_m: None,
            follow_phases: usize::MAX,
            surprise: None,
            commanded: false,
            clutch_pulled: 0.0,
            curve_grip_use: 0.0,
        }
    }

    /// A rider who follows `trace` with the tuning `params` (`docs/model.md` §10.1).
    pub fn follow(trace: SpeedTrace, params: FollowerParams) -> Self {
        Self {
            follower: Some(Follower {
                trace,
                params,
                max_decel_m_s2: None,
            }),
            ..Self::with_phases(vec![Phase::throttle(Trigger::Time(0.0), 0.0)])
        }
    }

    /// The look-ahead rider on a route (`docs/model.md` §10.2): the follower with `params`
    /// tracks `plan`'s target over distance, braking no harder than the plan's comfortable
    /// deceleration `comfort_decel_m_s2`.
    pub fn look_ahead(plan: &RoutePlan, params: FollowerParams, comfort_decel_m_s2: f64) -> Self {
        Self {
            follower: Some(Follower {
                trace: plan.target.clone(),
                params,
                max_decel_m_s2: Some(comfort_decel_m_s2),
            }),
            ..Self::with_phases(vec![Phase::throttle(Trigger::Time(0.0), 0.0)])
        }
    }

    /// [`Rider::look_ahead`], surprised by `surprise`: he follows the plan until his centre of
    /// gravity reaches `surprise.seen_at_m` and for the reaction time after it (the follower
    /// still riding), then closes the throttle, disconnects the drive and brakes both wheels
    /// as the manoeuvre `m` says (the emergency stop of §10: its level, lever ramp and grip
    /// margin in curves); the run ends when the speed falls below `stop_m_s`.
    pub fn surprised(mut self, surprise: Surprise, m: &ManoeuvreParams, stop_m_s: f64) -> Self {
        let mut seen = Phase::throttle(Trigger::Distance(surprise.seen_at_m), 0.0);
        seen.gear = None;
        self.phases = vec![
            self.phases[0],
            seen,
            Phase::brake(
                Trigger::After(surprise.reaction_s),
                m.brake_level,
                m.lever_ramp_s,
            ),
        ];
        self.follow_phases = 2;
        self.stop_below_m_s = Some(stop_m_s);
        self.surprise = Some(surprise);
        self.curve_grip_use = m.curve_grip_use;
        self
    }

    /// Whether the follower commands in phase `i`.
    #[inline]
    pub fn follows_in(&self, i: usize) -> bool {
        self.follower.is_some() && i < self.follow_phases
    }

    /// The emergency stop of the manoeuvre `m` from brake onset (t = 0 here; the reaction time
    /// is covered at constant speed before it): throttle closed, drive disconnected, both
    /// brakes to `m.brake_level` over `m.lever_ramp_s`, eased in curves by
    /// `m.curve_grip_use`, the run ending when the speed falls below `stop_m_s`.
    pub fn emergency_stop(m: &ManoeuvreParams, stop_m_s: f64) -> Self {
        Self {
            stop_below_m_s: Some(stop_m_s),
            curve_grip_use: m.curve_grip_use,
            ..Self::with_phases(vec![Phase::brake(
                Trigger::Time(0.0),
                m.brake_level,
                m.lever_ramp_s,
            )])
        }
    }

    /// A rider whose commands come from outside (an FMU's inputs, `docs/model.md` §19): one
    /// phase, drive connected, brake levels reached at once (the actuators' own lag acts),
    /// changed between integrations by [`Rider::set_commands`].
    pub fn commanded(throttle: f64, brake_front: f64, brake_rear: f64) -> Result<Self, RiderError> {
        let mut r = Self::schedule(vec![Phase {
            brake_front,
            brake_rear,
            ..Phase::throttle(Trigger::Time(0.0), throttle)
        }])?;
        r.commanded = true;
        Ok(r)
    }

    /// Set the commands of a [`Rider::commanded`] rider; each lies in [0, 1].
    pub fn set_commands(
        &mut self,
        throttle: f64,
        brake_front: f64,
        brake_rear: f64,
    ) -> Result<(), RiderError> {
        if !self.commanded {
            return Err(RiderError(
                "only a commanded rider takes commands from outside".into(),
            ));
        }
        for (name, v) in [
            ("throttle", throttle),
            ("brake_front", brake_front),
            ("brake_rear", brake_rear),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(RiderError(format!(
                    "{name} = {v}: expected a number in [0, 1]"
                )));
            }
        }
        let p = &mut self.phases[0];
        p.throttle = throttle;
        p.brake_front = brake_front;
        p.brake_rear = brake_rear;
        Ok(())
    }

    /// Pull the clutch lever of a [`Rider::commanded`] rider to `pulled` ∈ [0, 1] (0
    /// released, 1 pulled in fully): a lever clutch's engagement is `1 − pulled`
    /// (`docs/model.md` §6, §19). While it is not released the gearbox's schedule does not
    /// shift (as with a phase's drive disconnected).
    pub fn set_clutch(&mut self, pulled: f64) -> Result<(), RiderError> {
        if !self.commanded {
            return Err(RiderError(
                "only a commanded rider takes commands from outside".into(),
            ));
        }
        if !(pulled.is_finite() && (0.0..=1.0).contains(&pulled)) {
            return Err(RiderError(format!(
                "clutch = {pulled}: expected a number in [0, 1]"
            )));
        }
        self.clutch_pulled = pulled;
        Ok(())
    }

    /// How far the clutch lever is pulled from outside ∈ [0, 1] ([`Rider::set_clutch`]; 0
    /// for a schedule or a follower).
    #[inline]
    pub fn clutch_pulled(&self) -> f64 {
        self.clutch_pulled
    }

    /// Select the gear of a [`Rider::commanded`] rider (`None`: the gearbox's own schedule
    /// shifts); a gear is counted from 1.
    pub fn set_gear(&mut self, gear: Option<u32>) -> Result<(), RiderError> {
        if !self.commanded {
            return Err(RiderError(
                "only a commanded rider takes commands from outside".into(),
            ));
        }
        if gear == Some(0) {
            return Err(RiderError("gear = 0: expected a gear from 1".into()));
        }
        self.phases[0].gear = gear;
        Ok(())
    }

    /// A schedule. Triggers after the first must increase (times among times, distances
    /// among distances); every level lies in [0, 1].
    pub fn schedule(phases: Vec<Phase>) -> Result<Self, RiderError> {
        if phases.is_empty() {
            return Err(RiderError(
                "a rider schedule needs at least one phase".into(),
            ));
        }
        let (mut last_t, mut last_x) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for (i, p) in phases.iter().enumerate() {
            for (name, v) in [
                ("throttle", p.throttle),
                ("brake_front", p.brake_front),
                ("brake_rear", p.brake_rear),
            ] {
                if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                    return Err(RiderError(format!(
                        "phase {i}: {name} = {v}: expected a number in [0, 1]"
                    )));
                }
            }
            if !(p.brake_ramp_s.is_finite() && p.brake_ramp_s >= 0.0) {
                return Err(RiderError(format!(
                    "phase {i}: brake_ramp_s = {}: expected a number >= 0",
                    p.brake_ramp_s
                )));
            }
            if i == 0 {
                continue;
            }
            match p.start {
                Trigger::Time(t) if t.is_finite() && t > last_t => last_t = t,
                Trigger::Distance(x) if x.is_finite() && x > last_x => last_x = x,
                Trigger::After(d) if d.is_finite() && d >= 0.0 => {}
                Trigger::After(d) => {
                    return Err(RiderError(format!(
                        "phase {i}: {d} s after the previous phase: expected a finite time >= 0"
                    )))
                }
                Trigger::Time(t) => {
                    return Err(RiderError(format!(
                        "phase {i}: start time {t} s: expected a finite time after the previous phase's"
                    )))
                }
                Trigger::Distance(x) => {
                    return Err(RiderError(format!(
                        "phase {i}: start distance {x} m: expected a finite distance after the previous phase's"
                    )))
                }
            }
        }
        Ok(Self::with_phases(phases))
    }

    /// The phases.
    pub fn phases(&self) -> &[Phase] {
        &self.phases
    }

    /// Whether any phase applies a brake (the brake states exist only then).
    pub fn uses_brakes(&self) -> bool {
        self.commanded
            || self.follower.is_some()
            || self
                .phases
                .iter()
                .any(|p| p.brake_front > 0.0 || p.brake_rear > 0.0)
    }

    /// Whether the rider selects the gears (some phase names one): then the gearbox's own
    /// schedule is off.
    pub fn selects_gears(&self) -> bool {
        self.phases.iter().any(|p| p.gear.is_some())
    }

    /// Whether any phase disconnects the drive.
    pub fn disconnects(&self) -> bool {
        self.phases.iter().any(|p| !p.drive_connected)
    }

    /// Whether the drive is connected again after being disconnected.
    pub fn reconnects(&self) -> bool {
        self.phases
            .windows(2)
            .any(|w| !w[0].drive_connected && w[1].drive_connected)
    }

    /// The commands of phase `i`, entered at `since_s`, at time `t`.
    #[inline]
    pub fn inputs(&self, i: usize, since_s: f64, t: f64) -> Inputs {
        let p = &self.phases[i];
        let ramp = if p.brake_ramp_s <= 0.0 {
            1.0
        } else {
            ((t - since_s) / p.brake_ramp_s).clamp(0.0, 1.0)
        };
        Inputs {
            throttle: p.throttle,
            brake_front: p.brake_front * ramp,
            brake_rear: p.brake_rear * ramp,
            drive_connected: p.drive_connected,
            clutch_lever: if p.drive_connected {
                lever_release(t - since_s, p.clutch_release_s) * (1.0 - self.clutch_pulled)
            } else {
                0.0
            },
        }
    }

    /// The phase after `i`, if any.
    #[inline]
    pub fn next(&self, i: usize) -> Option<&Phase> {
        self.phases.get(i + 1)
    }
}
