//! Simulation results (python-control's names: time, states, inputs, outputs) and their status.

use crate::error::SimError;
use serde::{Deserialize, Serialize};

/// How a simulation ended. A diverged run keeps its trajectory up to `time`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[must_use]
pub enum SimStatus {
    /// Reached the horizon.
    Completed,
    /// Stopped early: a non-finite state or one beyond the divergence bound.
    Diverged {
        /// When.
        time: f64,
        /// Why.
        reason: String,
    },
    /// Stopped because the scheduling parameters left the TP model's domain Ω (only when
    /// `SimSettings::stop_outside_domain` asks for it): the guarantee no longer holds there.
    LeftDomain {
        /// When (the start of the step whose parameters were outside).
        time: f64,
        /// The scheduling parameters at that time.
        params: Vec<f64>,
    },
}

impl SimStatus {
    /// The status names, as [`SimStatus::name`] gives them.
    pub const NAMES: &'static [&'static str] = &["Completed", "Diverged", "LeftDomain"];
    /// The variant's name ("Completed", "Diverged", "LeftDomain").
    pub fn name(&self) -> &'static str {
        match self {
            SimStatus::Completed => "Completed",
            SimStatus::Diverged { .. } => "Diverged",
            SimStatus::LeftDomain { .. } => "LeftDomain",
        }
    }
    /// When the run stopped early (`None` when it completed).
    pub fn stopped_at(&self) -> Option<f64> {
        match self {
            SimStatus::Completed => None,
            SimStatus::Diverged { time, .. } | SimStatus::LeftDomain { time, .. } => Some(*time),
        }
    }
}

/// A closed-loop time response.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "a simulation may have diverged: check `status`"]
pub struct Response {
    /// Time points, s.
    pub time: Vec<f64>,
    /// Plant states per time point.
    pub states: Vec<Vec<f64>>,
    /// Observer estimates per time point.
    pub estimates: Vec<Vec<f64>>,
    /// Inputs per time point.
    pub inputs: Vec<Vec<f64>>,
    /// Outputs per time point.
    pub outputs: Vec<Vec<f64>>,
    /// How the run ended.
    pub status: SimStatus,
    /// Time during which the scheduling parameters were outside the TP model's domain (weights
    /// saturated), s.
    pub time_outside_domain: f64,
    /// The scheduling parameters p per time point (recorded by [`crate::simulate_loop`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<Vec<f64>>,
    /// The vertex weights w_r(p) per time point (recorded by [`crate::simulate_loop`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub weights: Vec<Vec<f64>>,
}

impl Response {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Response {
            time: Vec::with_capacity(n),
            states: Vec::with_capacity(n),
            estimates: Vec::with_capacity(n),
            inputs: Vec::with_capacity(n),
            outputs: Vec::with_capacity(n),
            status: SimStatus::Completed,
            time_outside_domain: 0.0,
            params: Vec::new(),
            weights: Vec::new(),
        }
    }
    pub(crate) fn push(&mut self, t: f64, x: &[f64], xh: &[f64], u: &[f64], y: &[f64]) {
        self.time.push(t);
        self.states.push(x.to_vec());
        self.estimates.push(xh.to_vec());
        self.inputs.push(u.to_vec());
        self.outputs.push(y.to_vec());
    }
    /// Whether the run reached its horizon.
    pub fn success(&self) -> bool {
        self.status == SimStatus::Completed
    }
    /// The response, or [`SimError::Diverged`] for callers who want an error.
    pub fn ensure_completed(self) -> Result<Self, SimError> {
        match &self.status {
            SimStatus::Completed => Ok(self),
            SimStatus::Diverged { time, reason } => Err(SimError::Diverged { time: *time, reason: reason.clone() }),
            SimStatus::LeftDomain { time, params } => {
                Err(SimError::Diverged { time: *time, reason: format!("the scheduling parameters {params:?} left the TP model's domain") })
            }
        }
    }
    /// One state component over time.
    pub fn state(&self, i: usize) -> Vec<f64> {
        self.states.iter().map(|x| x[i]).collect()
    }
    /// One input component over time.
    pub fn input(&self, i: usize) -> Vec<f64> {
        self.inputs.iter().map(|x| x[i]).collect()
    }
}
