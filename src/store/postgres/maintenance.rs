//! Operational queries on PostgreSQL (those of [`crate::store::maintenance`]), the start-up
//! schema check, and the advisory lock that lets one node at a time run a maintenance pass.

use sqlx::{PgConnection, Row};

use super::Postgres;
use crate::store::maintenance::{newer_schema_error, results_problem};
use crate::store::{advisory_locks, StoreResult};

/// Takes the transaction-level advisory lock `key` if no other session holds it: true means
/// this node runs the pass, and the lock is released at the transaction's end, whatever it is.
pub(super) async fn lead(conn: &mut PgConnection, key: i64) -> StoreResult<bool> {
    Ok(sqlx::query_scalar("SELECT pg_try_advisory_xact_lock($1)")
        .bind(key)
        .fetch_one(conn)
        .await?)
}

impl Postgres {
    pub async fn count_queued(&self) -> StoreResult<i64> {
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE state = 'queued' AND parent_id IS NULL",
        )
        .fetch_one(&self.pool)
        .await?)
    }

    pub async fn count_queued_by(&self, submitted_by: &str) -> StoreResult<i64> {
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE submitted_by = $1 AND state = 'queued' \
             AND parent_id IS NULL",
        )
        .bind(submitted_by)
        .fetch_one(&self.pool)
        .await?)
    }

    pub async fn sweep_results_problem(&self, job_id: &str) -> StoreResult<Option<String>> {
        let row = sqlx::query(
            "SELECT r.point_count AS expected, \
                    (SELECT COUNT(*) FROM sweep_points p WHERE p.job_id = r.job_id) AS stored \
             FROM sweep_results r WHERE r.job_id = $1",
        )
        .bind(job_id)
        .fetch_optional(&self.pool)
        .await?;
        match row {
            None => Ok(results_problem(None)),
            Some(r) => Ok(results_problem(Some((
                r.try_get("expected")?,
                r.try_get("stored")?,
            )))),
        }
    }

    pub async fn delete_finished(&self, retain_days: u32, batch: u32) -> StoreResult<u64> {
        self.observed(async {
            let mut tx = self.pool.begin().await?;
            if !lead(&mut tx, advisory_locks::CLEANER).await? {
                tx.rollback().await?;
                return Ok(0);
            }
            let deleted = sqlx::query(
                "DELETE FROM jobs WHERE seq IN ( \
                    SELECT seq FROM jobs j \
                    WHERE j.state IN ('succeeded', 'failed', 'cancelled') \
                      AND j.finished_at IS NOT NULL \
                      AND j.finished_at < to_char((now() - make_interval(days => $1)) AT TIME ZONE 'UTC', \
                                                  'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"') \
                      AND j.parent_id IS NULL \
                      AND NOT EXISTS (SELECT 1 FROM designs d WHERE d.source_job_id = j.id) \
                    ORDER BY j.seq LIMIT $2)",
            )
            .bind(i32::try_from(retain_days).unwrap_or(i32::MAX))
            .bind(i64::from(batch.max(1)))
            .execute(&mut *tx)
            .await?
            .rows_affected();
            tx.commit().await?;
            Ok(deleted)
        })
        .await
    }
}

/// Refuses a database migrated by a newer wetclutch (see the SQLite check of the same name).
pub(super) async fn check_not_newer(conn: &mut PgConnection) -> StoreResult<()> {
    let has_table: bool = sqlx::query_scalar("SELECT to_regclass('_sqlx_migrations') IS NOT NULL")
        .fetch_one(&mut *conn)
        .await?;
    if !has_table {
        return Ok(());
    }
    let applied: Vec<i64> = sqlx::query_scalar("SELECT version FROM _sqlx_migrations")
        .fetch_all(&mut *conn)
        .await?;
    let known: Vec<i64> = sqlx::migrate!("./migrations/postgres")
        .iter()
        .map(|m| m.version)
        .collect();
    newer_schema_error(&applied, &known).map_or(Ok(()), Err)
}
