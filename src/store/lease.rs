//! What a worker holds while it runs a job: the claimed job and its lease predicate, and when
//! a job given back to the queue may be claimed again. Shared by the queue's verdicts, the
//! fan-out's suspension and both dialects' claims and reaper.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::schema::JobKind;

/// The lease predicate of every write a worker makes to its running job: the row must still be
/// running under this worker's lease and attempt. Binds $1 id, $2 owner, $3 attempt.
pub(crate) const HELD: &str = "id = $1 AND state = 'running' AND lease_owner = $2 AND attempt = $3";

/// A claimed job that is a fanned-out optimisation resuming (it keeps its progress).
pub(crate) const RESUMED: &str =
    "EXISTS (SELECT 1 FROM evaluation_batches b WHERE b.job_id = jobs.id)";

/// A job a worker holds the lease of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claimed {
    pub id: String,
    pub kind: JobKind,
    pub request: String,
    pub attempt: i64,
    pub max_attempts: i64,
    pub owner: String,
    /// The `x-request-id` of the submission, for the job's log lines.
    pub request_id: Option<String>,
    /// The user asked to cancel the job before this claim (a fanned-out optimisation resumed
    /// after its cancellation was requested while it ran): the run stops at once.
    pub cancel_requested: bool,
    /// The job's progress at the claim: 0, or where a resumed optimisation had got to, which
    /// its run's reports never go below.
    pub progress: f64,
}

/// How long a requeued job waits before it can be claimed again: `first` after the first
/// failed attempt, doubling with each further attempt, at most `max`. A job that crashes its
/// worker is then not retried in the same second, and a persistent fault does not spin.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryBackoff {
    pub first: Duration,
    pub max: Duration,
}

impl RetryBackoff {
    /// Retry at once (tests of the queue's own logic).
    pub const NONE: RetryBackoff = RetryBackoff {
        first: Duration::ZERO,
        max: Duration::ZERO,
    };

    /// The SQL expression of the earliest claim time [Unix ms, the lease clock] of a job
    /// requeued after its `attempt`-th attempt, with `first` and `max` [ms] bound to `$k` and
    /// `$k+1` ([`RetryBackoff::binds`]). The doubling is a shift of an integer cast to
    /// `INTEGER` on both dialects (PostgreSQL shifts no `int4` by a `bigint`), and the
    /// minimum a `CASE` (SQLite's `MIN` is PostgreSQL's `LEAST`).
    pub(crate) fn run_after(k: usize) -> String {
        let wait = format!(
            "${k} * (1 << CAST(CASE WHEN attempt < 1 THEN 0 WHEN attempt > 31 THEN 30 \
             ELSE attempt - 1 END AS INTEGER))"
        );
        let max = format!("${}", k + 1);
        format!("{{now_ms}} + CASE WHEN {wait} < {max} THEN {wait} ELSE {max} END")
    }

    /// The values of [`RetryBackoff::run_after`]'s binds, in order: first, max [ms].
    pub(crate) fn binds(self) -> [i64; 2] {
        let ms = |d: Duration| i64::try_from(d.as_millis()).unwrap_or(i64::MAX);
        [ms(self.first), ms(self.max)]
    }
}

impl Default for RetryBackoff {
    fn default() -> Self {
        Self {
            first: Duration::from_secs(1),
            max: Duration::from_secs(60),
        }
    }
}
