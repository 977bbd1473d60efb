//! The road: the environment the motorcycle rides in (gravity, air, wind) and the route —
//! grade and surface as functions of distance, looked up per wheel contact point
//! (`docs/model.md` §Road).

pub mod route;
pub mod surface;

pub use route::{Part, Route, Segment};

/// A road grade β (uphill positive) as the laws use it: its sine and cosine, computed once
/// (a segment's grade is read by every right-hand side). Built from radians with
/// `Grade::from(rad)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grade {
    /// sin β.
    pub sin: f64,
    /// cos β.
    pub cos: f64,
}

impl From<f64> for Grade {
    #[inline]
    fn from(rad: f64) -> Self {
        Self {
            sin: rad.sin(),
            cos: rad.cos(),
        }
    }
}

pub use surface::{Surface, SURFACE_NAMES};

use crate::chassis::tire::MagicFormula;

/// Gravity, air and wind: what surrounds the motorcycle everywhere on the route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Gravitational acceleration g, m/s².
    pub gravity_m_s2: f64,
    /// Air density ρ, kg/m³.
    pub air_density_kg_m3: f64,
    /// Headwind vw, m/s (positive blows against the motorcycle).
    pub headwind_m_s: f64,
}

impl Environment {
    /// The environment of a scenario: format-1 files keep these keys in `[body]`
    /// (`gravity_m_s2`, `air_density_kg_m3`, `headwind_km_per_h`).
    pub fn of(p: &crate::chassis::body::BodyParams) -> Self {
        Self {
            gravity_m_s2: p.gravity_m_s2,
            air_density_kg_m3: p.air_density_kg_m3,
            headwind_m_s: crate::units::km_h_to_m_s(p.headwind_km_per_h),
        }
    }
}

/// The road condition under one wheel: the surface's Magic-Formula coefficient set (the
/// study's per-surface curves) and a friction scale λμ (1 on the study's surfaces; a
/// load-dependent tire model reads its own coefficients and uses only λμ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadCondition {
    /// Surface coefficients B, C, D, E of `μ(κ)`.
    pub mf: MagicFormula,
    /// Friction scale λμ (dimensionless).
    pub friction_scale: f64,
    /// Mass of the loose layer a tire displaces per unit road area ρc·d, kg/m² (0 on a clean
    /// road; docs/model.md §8.5).
    pub contaminant_kg_per_m2: f64,
}

impl RoadCondition {
    /// Friction coefficient of this road at slip `κ`: the surface's `μ(κ)` times the
    /// friction scale λμ (`docs/model.md` §3, §8; what a load-independent tire law reads, and
    /// a segment's peak friction at its peak slip).
    #[inline]
    pub fn friction<S: crate::real::Real>(&self, kappa: S) -> S {
        self.mf.friction_coefficient(kappa) * self.friction_scale
    }

    /// The study's condition for a surface: its coefficients, λμ = 1.
    pub fn of(surface: &Surface) -> Self {
        Self {
            mf: surface.coefficients,
            friction_scale: 1.0,
            contaminant_kg_per_m2: surface.contaminant_kg_per_m2(),
        }
    }
}
