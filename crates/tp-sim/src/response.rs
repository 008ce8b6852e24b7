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
    /// The heap bytes one recorded point takes: its time and one row per recorded signal of the
    /// given lengths. A row is a `Vec` of its own: its header in the signal's outer vector, which
    /// may hold up to twice its length while it grows, and its allocation as glibc's malloc
    /// rounds it (payload + 8 up to a multiple of 16, at least 32). The memory limits of the
    /// loops count this, not the values alone (2.25× them for the wing's record). It is an
    /// estimate from below: the allocator's own bookkeeping and the outer vectors' reallocations
    /// can take more.
    pub fn point_bytes(rows: &[usize]) -> f64 {
        let header = std::mem::size_of::<Vec<f64>>() as f64;
        let alloc = |k: usize| if k == 0 { 0 } else { (8 * k + 8).div_ceil(16) * 16 }.max(32) as f64;
        2.0 * std::mem::size_of::<f64>() as f64 + rows.iter().map(|&k| 2.0 * header + alloc(k)).sum::<f64>()
    }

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
