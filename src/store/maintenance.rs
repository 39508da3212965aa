//! Operational queries: queue depth (backpressure), result integrity of finished jobs,
//! retention (the cleaner's deletes), and the start-up schema check.

use sqlx::Row;

use super::{Sqlite, StoreError, StoreResult};

impl Sqlite {
    /// Jobs waiting for a worker (served by the `jobs_claim` index).
    pub async fn count_queued(&self) -> StoreResult<i64> {
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE state = 'queued' AND parent_id IS NULL",
        )
        .fetch_one(self.reader())
        .await?)
    }

    /// Jobs of one submitter waiting for a worker (served by the `jobs_submitted_by` index).
    pub async fn count_queued_by(&self, submitted_by: &str) -> StoreResult<i64> {
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE submitted_by = ? AND state = 'queued' \
             AND parent_id IS NULL",
        )
        .bind(submitted_by)
        .fetch_one(self.reader())
        .await?)
    }

    /// Why a succeeded sweep's stored results are unusable, or `None` if they are complete:
    /// the summary row must exist and hold exactly as many point rows as it says it has. A
    /// succeeded job without them (a restored partial backup, a manual deletion) must never be
    /// shown as an empty success.
    pub async fn sweep_results_problem(&self, job_id: &str) -> StoreResult<Option<String>> {
        let row = sqlx::query(
            "SELECT r.point_count AS expected, \
                    (SELECT COUNT(*) FROM sweep_points p WHERE p.job_id = r.job_id) AS stored \
             FROM sweep_results r WHERE r.job_id = ?",
        )
        .bind(job_id)
        .fetch_optional(self.reader())
        .await?;
        match row {
            None => Ok(results_problem(None)),
            Some(r) => Ok(results_problem(Some((
                r.try_get("expected")?,
                r.try_get("stored")?,
            )))),
        }
    }

    /// Deletes up to `batch` finished jobs (succeeded, failed, cancelled) that finished more
    /// than `retain_days` days ago, with their results and attempts (by `ON DELETE CASCADE`),
    /// oldest first. An optimisation a saved design came from (`designs.source_job_id`) is
    /// kept, so a saved design can always be traced to the run it came from. Returns how many
    /// it deleted: fewer than `batch` means there are no more.
    pub async fn delete_finished(&self, retain_days: u32, batch: u32) -> StoreResult<u64> {
        let cutoff = format!("-{retain_days} days");
        self.observed(async {
            Ok(sqlx::query(
                "DELETE FROM jobs WHERE seq IN ( \
                    SELECT seq FROM jobs j \
                    WHERE j.state IN ('succeeded', 'failed', 'cancelled') \
                      AND j.finished_at IS NOT NULL \
                      AND j.finished_at < strftime('%Y-%m-%dT%H:%M:%fZ', 'now', ?) \
                      AND j.parent_id IS NULL \
                      AND NOT EXISTS (SELECT 1 FROM designs d WHERE d.source_job_id = j.id) \
                    ORDER BY j.seq LIMIT ?)",
            )
            .bind(cutoff)
            .bind(i64::from(batch.max(1)))
            .execute(self.writer())
            .await?
            .rows_affected())
        })
        .await
    }
}

/// The problem of a succeeded sweep's results given its summary's point count and the points
/// stored (`None`: no summary row).
pub(super) fn results_problem(counts: Option<(i64, i64)>) -> Option<String> {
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
pub(super) fn newer_schema_error(applied: &[i64], known: &[i64]) -> Option<StoreError> {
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

/// Versions of the migrations compiled into this binary.
fn known_versions() -> Vec<i64> {
    sqlx::migrate!("./migrations/sqlite")
        .iter()
        .map(|m| m.version)
        .collect()
}

/// Refuses a database written by a newer wetclutch: one that records a migration this binary
/// does not know. Running on it could corrupt data the newer schema relies on, and migrations
/// are forward-only, so the only safe answer is to stop with a clear message. (Changed
/// checksums of known migrations are refused by sqlx itself.)
pub(super) async fn check_not_newer(pool: &sqlx::SqlitePool) -> StoreResult<()> {
    let has_table: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = '_sqlx_migrations'",
    )
    .fetch_one(pool)
    .await?;
    if has_table == 0 {
        return Ok(());
    }
    let applied: Vec<i64> = sqlx::query_scalar("SELECT version FROM _sqlx_migrations")
        .fetch_all(pool)
        .await?;
    let known = known_versions();
    newer_schema_error(&applied, &known).map_or(Ok(()), Err)
}
