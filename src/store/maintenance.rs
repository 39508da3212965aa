//! Operational queries: queue depth (backpressure), result integrity of finished jobs,
//! retention pruning, and the start-up schema check.

use sqlx::Row;

use super::{Store, StoreError, StoreResult};

/// What a retention pass removed.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Pruned {
    pub jobs: u64,
}

impl Store {
    /// Jobs waiting for a worker (served by the `jobs_claim` index).
    pub async fn count_queued(&self) -> StoreResult<i64> {
        Ok(
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'queued'")
                .fetch_one(self.reader())
                .await?,
        )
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
        Ok(match row {
            None => Some("the job is recorded as succeeded but its results are missing".into()),
            Some(r) => {
                let expected: i64 = r.try_get("expected")?;
                let stored: i64 = r.try_get("stored")?;
                (expected != stored || expected == 0).then(|| {
                    format!(
                        "the job is recorded as succeeded but only {stored} of its {expected} result points are stored"
                    )
                })
            }
        })
    }

    /// Deletes finished jobs (succeeded, failed, cancelled) that finished more than
    /// `retain_days` days ago, with their results and attempts (by `ON DELETE CASCADE`). An
    /// optimisation whose front designs were saved (`POST …/pareto/{k}/design` names the design
    /// after its job) is kept, so a saved design can always be traced to the run it came from.
    /// Deletes in batches, so the single writer is never held for long.
    pub async fn prune_finished(&self, retain_days: u32) -> StoreResult<Pruned> {
        let cutoff = format!("-{retain_days} days");
        let mut pruned = Pruned::default();
        loop {
            let n = self.observed(self.prune_batch(&cutoff)).await?;
            pruned.jobs += n;
            if n < PRUNE_BATCH {
                return Ok(pruned);
            }
        }
    }

    /// Deletes up to [`PRUNE_BATCH`] prunable jobs finished before `now + cutoff`.
    async fn prune_batch(&self, cutoff: &str) -> StoreResult<u64> {
        Ok(sqlx::query(
            "DELETE FROM jobs WHERE seq IN ( \
                SELECT seq FROM jobs j \
                WHERE j.state IN ('succeeded', 'failed', 'cancelled') \
                  AND j.finished_at IS NOT NULL \
                  AND j.finished_at < strftime('%Y-%m-%dT%H:%M:%fZ', 'now', ?) \
                  AND NOT EXISTS (SELECT 1 FROM designs d \
                                  WHERE d.name LIKE 'optimisation ' || j.id || ' front design %') \
                LIMIT 500)",
        )
        .bind(cutoff)
        .execute(self.writer())
        .await?
        .rows_affected())
    }
}

/// Jobs one pruning statement deletes at most (the `LIMIT` above).
const PRUNE_BATCH: u64 = 500;

/// Versions of the migrations compiled into this binary.
fn known_versions() -> Vec<i64> {
    sqlx::migrate!("./migrations")
        .iter()
        .map(|m| m.version)
        .collect()
}

/// Refuses a database written by a newer wetclutch: one that records a migration this binary
/// does not know. Running on it could corrupt data the newer schema relies on, and migrations
/// are forward-only, so the only safe answer is to stop with a clear message. (Changed
/// checksums of known migrations are refused by sqlx itself.)
pub async fn check_not_newer(pool: &sqlx::SqlitePool) -> StoreResult<()> {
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
    let unknown: Vec<i64> = applied.into_iter().filter(|v| !known.contains(v)).collect();
    if unknown.is_empty() {
        Ok(())
    } else {
        Err(StoreError::NewerSchema(format!(
            "the database was migrated by a newer wetclutch (unknown migration versions {unknown:?}; \
             this binary knows up to {}); refusing to start. Run the newer binary, or restore a backup",
            known.iter().max().copied().unwrap_or(0)
        )))
    }
}
