//! Placeholder until the Imu assembler lands (same API).
use crate::ros::{AccelerationBlock, Imu};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImuAxis {
    X,
    Y,
    Z,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImuSensorConfig {
    pub topic: String,
    pub sensor_id: String,
    pub axis: ImuAxis,
    pub sample_rate_hz: f64,
    pub rate_tolerance: f64,
    pub block_samples: usize,
}

impl ImuSensorConfig {
    pub fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

pub struct ImuAssembler {
    cfg: ImuSensorConfig,
}

pub struct ImuPush {
    pub blocks: Vec<AccelerationBlock>,
    pub bad: Option<super::BadCause>,
}

impl ImuAssembler {
    pub fn new(cfg: ImuSensorConfig) -> Result<ImuAssembler, String> {
        Ok(ImuAssembler { cfg })
    }
    pub fn config(&self) -> &ImuSensorConfig {
        &self.cfg
    }
    pub fn push(&mut self, _imu: &Imu) -> ImuPush {
        ImuPush {
            blocks: vec![],
            bad: None,
        }
    }
    pub fn flush(&mut self) -> Option<AccelerationBlock> {
        None
    }
}
