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

/// Values reserved up front when the whole record's reservation is refused.
const FALLBACK_RESERVE: usize = 1 << 16;

/// One recorded signal: a row of [`Samples::width`] values per time point, all rows in one
/// row-major buffer (one allocation for the whole run, not one per point; Python sees it as a
/// (time points, width) array).
///
/// Rows are read like a slice of rows: `s[k]` is row k, `s.iter()` goes over the rows,
/// [`Samples::column`] gives one component over time and [`Samples::as_flat`] the buffer itself.
/// In JSON it is an array of rows, as before.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Samples {
    width: usize,
    len: usize,
    data: Vec<f64>,
}

impl Samples {
    /// No rows yet, each to have `width` values.
    pub fn new(width: usize) -> Self {
        Samples { width, len: 0, data: Vec::new() }
    }
    /// No rows yet, room for `rows` of them (reserved when the allocator grants it, else the
    /// buffer grows as rows come: a reservation refused is not an abort).
    pub fn with_capacity(width: usize, rows: usize) -> Self {
        let mut data = Vec::new();
        if data.try_reserve_exact(width.saturating_mul(rows)).is_err() {
            data.reserve(width.saturating_mul(rows).min(FALLBACK_RESERVE));
        }
        Samples { width, len: 0, data }
    }
    /// The rows given (all of one length).
    ///
    /// # Errors
    /// [`SimError::Shape`] naming the first row whose length differs from the first row's.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self, SimError> {
        let width = rows.first().map_or(0, |r| r.as_ref().len());
        let mut s = Samples::with_capacity(width, rows.len());
        for (k, r) in rows.iter().enumerate() {
            s.push(r.as_ref()).map_err(|_| crate::error::shape(format!("row {k} of the samples"), width, r.as_ref().len()))?;
        }
        Ok(s)
    }
    /// Values per row.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows (time points).
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Row k, if there is one.
    pub fn get(&self, k: usize) -> Option<&[f64]> {
        (k < self.len).then(|| &self.data[k * self.width..(k + 1) * self.width])
    }
    /// The first row.
    pub fn first(&self) -> Option<&[f64]> {
        self.get(0)
    }
    /// The last row.
    pub fn last(&self) -> Option<&[f64]> {
        self.len.checked_sub(1).and_then(|k| self.get(k))
    }
    /// The rows in time order.
    pub fn iter(&self) -> Rows<'_> {
        Rows { samples: self, front: 0, back: self.len }
    }
    /// Component i of every row, in time order.
    ///
    /// # Panics
    /// When i ≥ [`Samples::width`] and there are rows (as indexing a row would).
    pub fn column(&self, i: usize) -> Vec<f64> {
        self.iter().map(|r| r[i]).collect()
    }
    /// The rows one after another (row-major, `len × width` values).
    pub fn as_flat(&self) -> &[f64] {
        &self.data
    }
    /// Heap bytes of the buffer (its capacity, which may exceed its rows).
    pub fn heap_bytes(&self) -> usize {
        self.data.capacity() * std::mem::size_of::<f64>()
    }
    /// The rows as vectors of their own.
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        self.iter().map(<[f64]>::to_vec).collect()
    }
    /// Appends a row.
    ///
    /// # Errors
    /// [`SimError::Shape`] when the row does not have [`Samples::width`] values.
    pub fn push(&mut self, row: &[f64]) -> Result<(), SimError> {
        if row.len() != self.width {
            return Err(crate::error::shape("a row of the samples", self.width, row.len()));
        }
        self.push_row(row);
        Ok(())
    }
    /// Appends a row the loop knows to have the width.
    #[inline]
    pub(crate) fn push_row(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.width);
        self.data.extend_from_slice(row);
        self.len += 1;
    }
}

impl std::ops::Index<usize> for Samples {
    type Output = [f64];
    fn index(&self, k: usize) -> &[f64] {
        assert!(k < self.len, "row {k} of {} recorded", self.len);
        &self.data[k * self.width..(k + 1) * self.width]
    }
}

/// The rows of [`Samples`] in time order.
#[derive(Clone, Debug)]
pub struct Rows<'a> {
    samples: &'a Samples,
    front: usize,
    back: usize,
}

impl<'a> Iterator for Rows<'a> {
    type Item = &'a [f64];
    fn next(&mut self) -> Option<&'a [f64]> {
        (self.front < self.back).then(|| {
            self.front += 1;
            &self.samples[self.front - 1]
        })
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.back - self.front;
        (n, Some(n))
    }
}

impl DoubleEndedIterator for Rows<'_> {
    fn next_back(&mut self) -> Option<Self::Item> {
        (self.front < self.back).then(|| {
            self.back -= 1;
            &self.samples[self.back]
        })
    }
}

impl ExactSizeIterator for Rows<'_> {}

impl<'a> IntoIterator for &'a Samples {
    type Item = &'a [f64];
    type IntoIter = Rows<'a>;
    fn into_iter(self) -> Rows<'a> {
        self.iter()
    }
}

impl Serialize for Samples {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.iter())
    }
}

impl<'de> Deserialize<'de> for Samples {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let rows = Vec::<Vec<f64>>::deserialize(deserializer)?;
        Samples::from_rows(&rows).map_err(serde::de::Error::custom)
    }
}

/// A closed-loop time response.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "a simulation may have diverged: check `status`"]
pub struct Response {
    /// Time points, s.
    pub time: Vec<f64>,
    /// Plant states per time point.
    pub states: Samples,
    /// Observer estimates per time point.
    pub estimates: Samples,
    /// Inputs per time point.
    pub inputs: Samples,
    /// Outputs per time point.
    pub outputs: Samples,
    /// How the run ended.
    pub status: SimStatus,
    /// Time during which the scheduling parameters were outside the TP model's domain (weights
    /// saturated), s.
    pub time_outside_domain: f64,
    /// The scheduling parameters p per time point (recorded by [`crate::simulate_loop`]).
    #[serde(default, skip_serializing_if = "Samples::is_empty")]
    pub params: Samples,
    /// The vertex weights w_r(p) per time point (recorded by [`crate::simulate_loop`]).
    #[serde(default, skip_serializing_if = "Samples::is_empty")]
    pub weights: Samples,
}

impl Response {
    /// The bytes one recorded point takes: its time and one row of each recorded signal of the
    /// given lengths, 8 bytes a value ([`Samples`] keeps a signal in one buffer). The loops
    /// reserve their recorded points up front, so this is what the record holds; the limits of
    /// the loops count it.
    pub fn point_bytes(rows: &[usize]) -> f64 {
        (std::mem::size_of::<f64>() * (1 + rows.iter().sum::<usize>())) as f64
    }

    /// Room for `points` recorded points of signals of widths n (x, x̂), m, q and, when the
    /// schedule is recorded, `schedule` = (parameters, vertices).
    pub(crate) fn with_capacity(points: usize, (n, m, q): (usize, usize, usize), schedule: Option<(usize, usize)>) -> Self {
        let (np, nv) = schedule.unwrap_or((0, 0));
        let sched_points = if schedule.is_some() { points } else { 0 };
        Response {
            time: Vec::with_capacity(points),
            states: Samples::with_capacity(n, points),
            estimates: Samples::with_capacity(n, points),
            inputs: Samples::with_capacity(m, points),
            outputs: Samples::with_capacity(q, points),
            status: SimStatus::Completed,
            time_outside_domain: 0.0,
            params: Samples::with_capacity(np, sched_points),
            weights: Samples::with_capacity(nv, sched_points),
        }
    }
    #[inline]
    pub(crate) fn push(&mut self, t: f64, x: &[f64], xh: &[f64], u: &[f64], y: &[f64]) {
        self.time.push(t);
        self.states.push_row(x);
        self.estimates.push_row(xh);
        self.inputs.push_row(u);
        self.outputs.push_row(y);
    }
    /// Heap bytes the recorded signals hold (their buffers' capacities): what
    /// [`Response::point_bytes`] counts per point when the record was reserved up front.
    pub fn heap_bytes(&self) -> usize {
        let signals = [&self.states, &self.estimates, &self.inputs, &self.outputs, &self.params, &self.weights];
        self.time.capacity() * std::mem::size_of::<f64>() + signals.iter().map(|s| s.heap_bytes()).sum::<usize>()
    }
    /// Records the schedule of the last pushed point: its parameters and vertex weights.
    #[inline]
    pub(crate) fn push_schedule(&mut self, p: &[f64], w: &[f64]) {
        self.params.push_row(p);
        self.weights.push_row(w);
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
        self.states.column(i)
    }
    /// One input component over time.
    pub fn input(&self, i: usize) -> Vec<f64> {
        self.inputs.column(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<Vec<f64>> {
        vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0], vec![7.0, 8.0, 9.5]]
    }

    #[test]
    fn samples_read_like_the_rows_they_were_given() {
        let r = rows();
        let s = Samples::from_rows(&r).unwrap();
        assert_eq!((s.len(), s.width(), s.is_empty()), (3, 3, false));
        assert_eq!(s.as_flat(), &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.5]);
        for (k, row) in r.iter().enumerate() {
            assert_eq!(&s[k], row.as_slice());
            assert_eq!(s.get(k), Some(row.as_slice()));
        }
        assert_eq!(s.get(3), None);
        assert_eq!((s.first(), s.last()), (Some(&[1.0, 2.0, 3.0][..]), Some(&[7.0, 8.0, 9.5][..])));
        assert_eq!(s.iter().rev().map(|x| x[0]).collect::<Vec<_>>(), vec![7.0, 4.0, 1.0]);
        assert_eq!(s.iter().len(), 3);
        assert_eq!(s.column(2), vec![3.0, 6.0, 9.5]);
        assert_eq!(s.to_rows(), r);
        assert_eq!((&s).into_iter().count(), 3);
        let empty = Samples::new(4);
        assert_eq!((empty.len(), empty.width(), empty.first(), empty.last()), (0, 4, None, None));
        // Rows of no values still count as rows.
        let zero = Samples::from_rows(&[Vec::<f64>::new(), Vec::new()]).unwrap();
        assert_eq!((zero.len(), zero.width(), zero.iter().count(), &zero[1]), (2, 0, 2, &[][..]));
    }

    #[test]
    fn a_row_of_another_width_is_a_shape_error() {
        let mut s = Samples::new(2);
        assert!(s.push(&[1.0, 2.0]).is_ok());
        match s.push(&[1.0]) {
            Err(SimError::Shape { expected, found, .. }) => assert_eq!((expected.as_str(), found.as_str()), ("2", "1")),
            other => panic!("{other:?}"),
        }
        assert_eq!(s.len(), 1);
        match Samples::from_rows(&[vec![1.0, 2.0], vec![3.0]]) {
            Err(SimError::Shape { what, .. }) => assert!(what.contains("row 1"), "{what}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn samples_are_json_arrays_of_rows_both_ways() {
        let r = rows();
        let s = Samples::from_rows(&r).unwrap();
        assert_eq!(serde_json::to_string(&s).unwrap(), serde_json::to_string(&r).unwrap());
        let back: Samples = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back, s);
        let ragged = serde_json::from_str::<Samples>("[[1.0, 2.0], [3.0]]").unwrap_err();
        assert!(ragged.to_string().contains("row 1"), "{ragged}");
        // A response without its schedule leaves those keys out, and reads back without them.
        let mut resp = Response::with_capacity(2, (3, 1, 1), None);
        resp.push(0.0, &[1.0, 2.0, 3.0], &[0.0; 3], &[0.5], &[1.0]);
        let text = serde_json::to_string(&resp).unwrap();
        assert!(text.contains("\"states\":[[1.0,2.0,3.0]]") && !text.contains("params"), "{text}");
        let back: Response = serde_json::from_str(&text).unwrap();
        assert_eq!((back.states, back.params.len()), (resp.states, 0));
    }

    #[test]
    fn a_record_reserved_up_front_holds_what_point_bytes_counts() {
        let mut resp = Response::with_capacity(5, (4, 1, 2), Some((4, 24)));
        for k in 0..5 {
            resp.push(k as f64, &[0.0; 4], &[0.0; 4], &[0.0], &[0.0; 2]);
            resp.push_schedule(&[0.0; 4], &[0.0; 24]);
        }
        assert_eq!(Response::point_bytes(&[4, 4, 1, 2, 4, 24]), 320.0);
        assert_eq!(resp.heap_bytes() as f64, 5.0 * Response::point_bytes(&[4, 4, 1, 2, 4, 24]));
    }
}
