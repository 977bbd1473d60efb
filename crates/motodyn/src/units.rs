//! Unit conversions, applied once at the boundary between files/reports and the SI model.

/// rad/s per rpm.
pub const RAD_S_PER_RPM: f64 = std::f64::consts::PI / 30.0;
/// m/s per km/h.
pub const M_S_PER_KM_H: f64 = 1.0 / 3.6;
/// Coulomb per ampere-hour.
pub const C_PER_AH: f64 = 3600.0;

/// rpm → rad/s.
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * RAD_S_PER_RPM
}

/// rad/s → rpm.
pub fn rad_s_to_rpm(rad_s: f64) -> f64 {
    rad_s / RAD_S_PER_RPM
}

/// km/h → m/s.
pub fn km_h_to_m_s(km_h: f64) -> f64 {
    km_h * M_S_PER_KM_H
}

/// m/s → km/h.
pub fn m_s_to_km_h(m_s: f64) -> f64 {
    m_s / M_S_PER_KM_H
}
