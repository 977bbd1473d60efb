//! A route: consecutive segments, each with a grade and a road condition, from a start
//! distance on. The position `x` of the motorcycle is the distance of its centre of gravity
//! along the route; the front contact point is at `x + a`, the rear one at `x − b`
//! (`docs/model.md` §Road). A uniform road is the one-segment route.
//!
//! Within a segment nothing depends on the position, so the position stays a quadrature of
//! the solver; crossing a boundary is an event that the solver locates and restarts at.

use super::{Grade, RoadCondition};

/// One stretch of road, from `start_m` to the next segment's start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start distance, m (the first segment also covers everything before it).
    pub start_m: f64,
    /// Grade β (uphill positive).
    pub grade: Grade,
    /// Road condition.
    pub road: RoadCondition,
    /// Peak-friction slip κ* of the condition's μ(κ) (for the ABS target), found once.
    pub peak_slip: f64,
    /// Peak friction coefficient of the condition, its μ(κ*) times its friction scale (the
    /// curve speeds and the brake limit in a curve read it), found once with `peak_slip`:
    /// to the bit the tire law's friction at `peak_slip` ([`crate::chassis::tire::TireLaw::friction`]),
    /// which the peak forces (the outputs' friction use, the follower's grip, a curve's
    /// lateral grip) take from here instead of evaluating the Magic Formula again.
    pub peak_friction: f64,
    /// Curvature of the path 1/R, 1/m (0 on a straight; the sign, the side of the bend,
    /// does not matter to the longitudinal model).
    pub curvature_per_m: f64,
    /// Speed limit, m/s (`+∞`: none).
    pub speed_limit_m_s: f64,
}

/// What a segment is made of, as [`Route::from_parts`] takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Part {
    /// Start distance, m (`−∞` or anything for the first).
    pub start_m: f64,
    /// Grade, rad (uphill positive).
    pub grade_rad: f64,
    /// Road condition.
    pub road: RoadCondition,
    /// Curve radius, m (`+∞`: straight).
    pub curve_radius_m: f64,
    /// Speed limit, m/s (`+∞`: none).
    pub speed_limit_m_s: f64,
}

impl Part {
    /// A straight stretch without a speed limit.
    pub fn straight(start_m: f64, grade_rad: f64, road: RoadCondition) -> Self {
        Self {
            start_m,
            grade_rad,
            road,
            curve_radius_m: f64::INFINITY,
            speed_limit_m_s: f64::INFINITY,
        }
    }
}

/// Segments in increasing order of start.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    segments: Vec<Segment>,
}

/// Why a route cannot be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RouteError(pub String);

impl Route {
    /// A uniform road.
    pub fn uniform(grade_rad: f64, road: RoadCondition) -> Self {
        Self::new(vec![(f64::NEG_INFINITY, grade_rad, road)]).expect("one segment is a route")
    }

    /// A route from `(start_m, grade_rad, condition)` triples; starts must increase strictly
    /// and be finite except the first, and every grade must lie within ±45°.
    pub fn new(parts: Vec<(f64, f64, RoadCondition)>) -> Result<Self, RouteError> {
        Self::from_parts(
            parts
                .into_iter()
                .map(|(s, g, r)| Part::straight(s, g, r))
                .collect(),
        )
    }

    /// A route from its parts: starts as in [`Route::new`], curve radii ≥ 1 m (or `+∞`),
    /// speed limits > 0 (or `+∞`).
    pub fn from_parts(parts: Vec<Part>) -> Result<Self, RouteError> {
        if parts.is_empty() {
            return Err(RouteError("a route needs at least one segment".into()));
        }
        let mut segments = Vec::with_capacity(parts.len());
        for (i, part) in parts.into_iter().enumerate() {
            let Part {
                start_m: start,
                grade_rad: grade,
                road,
                curve_radius_m: radius,
                speed_limit_m_s: limit,
            } = part;
            if radius.is_nan() || radius < 1.0 {
                return Err(RouteError(format!(
                    "segment {i}: curve radius {radius} m: expected a radius >= 1 m (or none for a straight)"
                )));
            }
            if limit.is_nan() || limit <= 0.0 {
                return Err(RouteError(format!(
                    "segment {i}: speed limit {limit} m/s: expected a speed > 0 (or none)"
                )));
            }
            if i > 0 && !start.is_finite() {
                return Err(RouteError(format!(
                    "segment {i}: start_m = {start}: expected a finite distance"
                )));
            }
            if let Some(prev) = segments.last().map(|s: &Segment| s.start_m) {
                if start <= prev {
                    return Err(RouteError(format!(
                        "segment {i}: start_m = {start}: expected a distance > {prev} (the previous segment's start)"
                    )));
                }
            }
            if !(grade.is_finite() && grade.abs() <= std::f64::consts::FRAC_PI_4) {
                return Err(RouteError(format!(
                    "segment {i}: grade = {grade} rad: expected a grade within ±45°"
                )));
            }
            let (peak_slip, _) = road.mf.peak();
            segments.push(Segment {
                start_m: start,
                grade: Grade::from(grade),
                road,
                peak_slip,
                peak_friction: road.friction(peak_slip),
                curvature_per_m: 1.0 / radius,
                speed_limit_m_s: limit,
            });
        }
        Ok(Self { segments })
    }

    /// Where a ride or a route advice along this route ends unless told: 100 m past the last
    /// segment's start (past 0 for a uniform road), m.
    pub fn default_end_m(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.start_m.max(0.0)) + 100.0
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.segments.len()
    }

    /// Whether the route has no segment (never: [`Route::new`] refuses it).
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Index of the segment under distance `s`: the last one whose start is ≤ `s`
    /// (segment 0 for anything before the second start).
    pub fn index_at(&self, s: f64) -> usize {
        // segments are few: a linear scan from the end is both simple and fast
        let mut i = self.segments.len() - 1;
        while i > 0 && self.segments[i].start_m > s {
            i -= 1;
        }
        i
    }

    /// Segment `i`.
    #[inline]
    pub fn segment(&self, i: usize) -> &Segment {
        &self.segments[i]
    }

    /// Whether any segment is curved.
    pub fn has_curves(&self) -> bool {
        self.segments.iter().any(|s| s.curvature_per_m != 0.0)
    }

    /// Where, from distance `s` on, the road first curves: `s` itself on a curved segment, else
    /// the start of the next curved one (`None`: straight from `s` to the end).
    pub fn first_curve_from(&self, s: f64) -> Option<f64> {
        let i = self.index_at(s);
        if self.segments[i].curvature_per_m != 0.0 {
            return Some(s);
        }
        self.segments[i + 1..]
            .iter()
            .find(|g| g.curvature_per_m != 0.0)
            .map(|g| g.start_m)
    }

    /// Start of the segment after `i` (`+∞` for the last).
    #[inline]
    pub fn next_start(&self, i: usize) -> f64 {
        self.segments
            .get(i + 1)
            .map_or(f64::INFINITY, |s| s.start_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chassis::tire::TireLaw;
    use crate::real::{Dual, Real};
    use crate::road::surface::{Surface, SURFACE_NAMES};

    /// A segment's peak friction is, to the bit, the tire law's friction at the segment's
    /// peak slip — in `f64` and as the value of a dual number — on every named surface at
    /// several friction scales: the peak forces read it in place of that evaluation.
    #[test]
    fn a_segments_peak_friction_is_the_laws_friction_at_its_peak_slip() {
        for name in SURFACE_NAMES {
            for scale in [1.0, 0.37, 1.9] {
                let road = RoadCondition {
                    friction_scale: scale,
                    ..RoadCondition::of(&Surface::named(name).unwrap())
                };
                let route = Route::uniform(0.02, road);
                let seg = &route.segments()[0];
                let law = TireLaw::Surface;
                let plain = law.friction(seg.peak_slip, &seg.road);
                let dual = law.friction(Dual::<6>::cst(seg.peak_slip), &seg.road);
                assert_eq!(
                    seg.peak_friction.to_bits(),
                    plain.to_bits(),
                    "{name} × {scale}"
                );
                assert_eq!(
                    seg.peak_friction.to_bits(),
                    dual.re().to_bits(),
                    "{name} × {scale}"
                );
                assert!(seg.peak_friction > 0.0);
            }
        }
    }
}
