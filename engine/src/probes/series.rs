//! The recorded probe samples: one row per sample time, one column per probe.

use crate::scene::Probe;
use serde::Serialize;

/// Most rows a series keeps: past it the oldest half is dropped (and counted), so a
/// session left running for days holds at most this many rows (8 bytes plus 4 per probe
/// each).
pub const MAX_PROBE_ROWS: usize = 200_000;

/// Probe samples: `time[r]` and `values[r][p]` for row r and probe p.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ProbeSeries {
    /// One entry per probe, in scene order.
    pub probes: Vec<ProbeColumn>,
    /// Sample times, seconds.
    pub time: Vec<f64>,
    /// One row per sample time: each probe's value in its unit (NaN: no value).
    pub values: Vec<Vec<f32>>,
    /// Oldest rows dropped to stay within [`MAX_PROBE_ROWS`].
    pub dropped: u64,
}

/// What one column of a [`ProbeSeries`] holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProbeColumn {
    /// The probe's name.
    pub name: String,
    /// `height`, `pressure` or `front`.
    pub kind: &'static str,
    /// `m` or `Pa`.
    pub unit: &'static str,
}

impl ProbeSeries {
    /// An empty series with one column per probe.
    pub fn new(probes: &[Probe]) -> Self {
        Self {
            probes: probes
                .iter()
                .map(|p| ProbeColumn {
                    name: p.name().to_string(),
                    kind: p.kind(),
                    unit: p.unit(),
                })
                .collect(),
            ..Self::default()
        }
    }

    /// Appends one row at `t`, seconds.
    pub(crate) fn push(&mut self, t: f64, values: &[f32]) {
        if self.time.len() >= MAX_PROBE_ROWS {
            let half = MAX_PROBE_ROWS / 2;
            self.time.drain(..half);
            self.values.drain(..half);
            self.dropped += half as u64;
        }
        self.time.push(t);
        self.values.push(values.to_vec());
    }

    /// Appends another series' rows (the same probes), e.g. the samples taken since the
    /// last time they were handed over.
    pub fn extend(&mut self, more: ProbeSeries) {
        self.dropped += more.dropped;
        for (t, v) in more.time.into_iter().zip(more.values) {
            self.push(t, &v);
        }
    }

    /// The rows as CSV: a header `time_s,NAME_UNIT,…` (e.g. `H1_m`, `P1_Pa`), then one line
    /// per sample; a missing value is an empty field.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("time_s");
        for c in &self.probes {
            out.push_str(&format!(",{}_{}", c.name, c.unit));
        }
        out.push('\n');
        for (t, row) in self.time.iter().zip(&self.values) {
            out.push_str(&format!("{t:.6}"));
            for v in row {
                if v.is_finite() {
                    out.push_str(&format!(",{v}"));
                } else {
                    out.push(',');
                }
            }
            out.push('\n');
        }
        out
    }

    /// The values of the probe named `name`, one per row.
    pub fn column(&self, name: &str) -> Option<Vec<f32>> {
        let k = self.probes.iter().position(|c| c.name == name)?;
        Some(self.values.iter().map(|r| r[k]).collect())
    }
}
