//! Chain final drive — docs/model.md §7 (issue 13 item 3): a roller chain from the gearbox
//! output sprocket to the rear-wheel sprocket, with a constant efficiency.

use crate::error::Check;
use serde::{Deserialize, Serialize};

/// Chain drive parameters as written in scenario files (`layout = "chain"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChainParams {
    /// Teeth of the front (gearbox output) sprocket.
    pub front_sprocket_teeth: u32,
    /// Teeth of the rear-wheel sprocket.
    pub rear_sprocket_teeth: u32,
    /// Transmission efficiency η ∈ (0, 1] (a well-lubricated roller chain: about 0.98,
    /// Spicer et al. 2001).
    pub efficiency: f64,
}

impl Default for ChainParams {
    /// 15/60 teeth (ratio 4, the study's final drive) and an ideal chain.
    fn default() -> Self {
        Self {
            front_sprocket_teeth: 15,
            rear_sprocket_teeth: 60,
            efficiency: 1.0,
        }
    }
}

impl ChainParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        for (key, teeth) in [
            ("front_sprocket_teeth", self.front_sprocket_teeth),
            ("rear_sprocket_teeth", self.rear_sprocket_teeth),
        ] {
            if !(8..=150).contains(&teeth) {
                c.fail(key, teeth, "an integer in [8, 150]");
            }
        }
        c.efficiency("efficiency", self.efficiency);
        c
    }
}

/// A validated chain drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    /// Speed ratio `gC = z_rear/z_front` (sprocket speed over wheel speed).
    pub ratio: f64,
    /// Efficiency η.
    pub efficiency: f64,
}

impl Chain {
    /// Build from checked parameters.
    pub fn new(p: &ChainParams) -> Self {
        Self {
            ratio: f64::from(p.rear_sprocket_teeth) / f64::from(p.front_sprocket_teeth),
            efficiency: p.efficiency,
        }
    }
}
