//! Powertrain components, one constitutive law per module (docs/model.md §5–§3.6, §3.9–§3.13).

pub mod battery;
pub mod chain;
pub mod clutch;
pub mod cvt;
pub mod damper;
pub mod dc_motor;
pub mod differential;
pub mod engine;
pub mod fuel;
pub mod gear;
pub mod gearbox;
pub mod h_bridge;
pub mod pieces;
pub mod pmsm;
pub mod pwm;
pub mod torque_converter;
