//! Operational queries: queue depth (backpressure), result integrity of finished jobs,
//! retention (the cleaner's deletes), and the start-up schema check.

use super::error::{StoreError, StoreResult};
use super::statements::{
    binds, fetch_at_most_one, fetch_exactly_one, run, Dialect, Statements, Transaction,
    Transactional, TOP_LEVEL,
};

/// PostgreSQL advisory lock keys (`pg_try_advisory_xact_lock`) of the maintenance passes: a
/// node runs a pass only while it holds its key, so one node at a time reaps or cleans.
pub mod advisory_locks {
    /// The rescuer's pass ([`super::super::Store::reap`]).
    pub const RESCUER: i64 = 0x7765_7463_6c75_0001;
    /// The cleaner's pass ([`super::super::Store::delete_finished`]).
    pub const CLEANER: i64 = 0x7765_7463_6c75_0002;
}

/// Jobs waiting for a worker (served by the `jobs_claim` index).
pub(super) async fn count_queued(conn: &mut impl Transactional) -> StoreResult<i64> {
    let (n,): (i64,) = fetch_exactly_one(
        conn,
        &format!("SELECT COUNT(*) FROM jobs WHERE state = 'queued' AND {TOP_LEVEL}"),
        &[],
    )
    .await?;
    Ok(n)
}

/// Jobs of one submitter waiting for a worker (served by the `jobs_submitted_by` index).
pub(super) async fn count_queued_by(
    conn: &mut impl Transactional,
    submitted_by: &str,
) -> StoreResult<i64> {
    let (n,): (i64,) = fetch_exactly_one(
        conn,
        &format!(
            "SELECT COUNT(*) FROM jobs WHERE submitted_by = $1 AND state = 'queued' AND {TOP_LEVEL}"
        ),
        binds![submitted_by],
    )
    .await?;
    Ok(n)
}

/// Why a succeeded sweep's stored results are unusable, or `None` if they are complete: the
/// summary row must exist and hold exactly as many point rows as it says it has. A succeeded
/// job without them (a restored partial backup, a manual deletion) must never be shown as an
/// empty success.
pub(super) async fn sweep_results_problem(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Option<String>> {
    let counts: Option<(i64, i64)> = fetch_at_most_one(
        conn,
        "SELECT r.point_count AS expected, \
                (SELECT COUNT(*) FROM sweep_points p WHERE p.job_id = r.job_id) AS stored \
         FROM sweep_results r WHERE r.job_id = $1",
        binds![job_id],
    )
    .await?;
    Ok(results_problem(counts))
}

/// The time `$1` days ago as stored time text: the dialects' date arithmetic differs.
fn days_ago(dialect: Dialect) -> &'static str {
    match dialect {
        Dialect::Sqlite => "strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-' || $1 || ' days')",
        Dialect::Postgres => {
            "to_char((now() - make_interval(days => CAST($1 AS INTEGER))) AT TIME ZONE 'UTC', \
                     'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')"
        }
    }
}

/// Deletes up to `batch` finished jobs (succeeded, failed, cancelled) that finished more than
/// `retain_days` days ago, with their results and attempts (by `ON DELETE CASCADE`), oldest
/// first, on one node at a time. An optimisation a saved design came from
/// (`designs.source_job_id`) is kept, so a saved design can always be traced to the run it
/// came from. Returns how many it deleted: fewer than `batch` means there are no more.
pub(super) async fn delete_finished(
    conn: &mut impl Transactional,
    retain_days: u32,
    batch: u32,
) -> StoreResult<u64> {
    let mut tx = conn.begin().await?;
    if !tx.lead(advisory_locks::CLEANER).await? {
        tx.rollback().await?;
        return Ok(0);
    }
    let sql = format!(
        "DELETE FROM jobs WHERE seq IN ( \
            SELECT seq FROM jobs j \
            WHERE j.state IN ('succeeded', 'failed', 'cancelled') \
              AND j.finished_at IS NOT NULL AND j.finished_at < {cutoff} \
              AND j.{TOP_LEVEL} \
              AND NOT EXISTS (SELECT 1 FROM designs d WHERE d.source_job_id = j.id) \
            ORDER BY j.seq LIMIT $2)",
        cutoff = days_ago(tx.dialect())
    );
    let deleted = run(
        &mut tx,
        &sql,
        binds![i64::from(retain_days), i64::from(batch.max(1))],
    )
    .await?;
    tx.commit().await?;
    Ok(deleted)
}

/// The problem of a succeeded sweep's results given its summary's point count and the points
/// stored (`None`: no summary row).
fn results_problem(counts: Option<(i64, i64)>) -> Option<String> {
    match counts {
        None => Some("the job is recorded as succeeded but its results are missing".into()),
        Some((expected, stored)) => (expected != stored || expected == 0).then(|| {
            format!(
                "the job is recorded as succeeded but only {stored} of its {expected} result points are stored"
            )
        }),
    }
}

/// The refusal to run on a database that records migrations (`applied`) this binary does not
/// know (`known`), or `None`.
pub(crate) fn newer_schema_error(applied: &[i64], known: &[i64]) -> Option<StoreError> {
    let unknown: Vec<i64> = applied
        .iter()
        .copied()
        .filter(|v| !known.contains(v))
        .collect();
    (!unknown.is_empty()).then(|| {
        StoreError::NewerSchema(format!(
            "the database was migrated by a newer wetclutch (unknown migration versions {unknown:?}; \
             this binary knows up to {}); refusing to start. Run the newer binary, or restore a backup",
            known.iter().max().copied().unwrap_or(0)
        ))
    })
}
