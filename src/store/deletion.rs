//! Deleting a job or a stored design on a user's request (`DELETE /v1/jobs/{id}`,
//! `DELETE /v1/designs/{id}`), never leaving a dangling reference:
//! - a job only once it has finished (its results, attempts and evaluation parts go with it,
//!   by `ON DELETE CASCADE`), and not while a stored design was saved from its front
//!   (`designs.source_job_id`), so a saved design can always be traced to its run;
//! - a design not while any job names it, as its `design_id` or anywhere in its request (a
//!   calibration's experiments each name their own).
//!
//! On SQLite each deletion is one transaction that starts with its guarded `DELETE`, so it holds
//! the write lock from its first statement and the reason it reads for a refusal is the state
//! it refused. The PostgreSQL statements are in [`super::postgres`].

use sqlx::{Connection, SqliteConnection};

use super::jobs::JobState;
use super::writes::WriteOutcome;
use super::{Sqlite, StoreResult};

/// What deleting a job did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JobDeletion {
    Deleted,
    NotFound,
    /// Queued or running: it must finish, or be cancelled, first.
    Unfinished(JobState),
    /// The stored design of this id was saved from the job's front.
    SourceOf(String),
}

/// What deleting a design did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DesignDeletion {
    Deleted,
    NotFound,
    /// The job of this id names the design.
    UsedBy(String),
}

impl WriteOutcome for JobDeletion {
    fn changed(&self) -> bool {
        *self == JobDeletion::Deleted
    }
}

impl WriteOutcome for DesignDeletion {
    fn changed(&self) -> bool {
        *self == DesignDeletion::Deleted
    }
}

/// How a job's request names a design: as a JSON string (ids contain no character JSON
/// escapes, so the text is exactly this).
pub(super) fn quoted(design_id: &str) -> String {
    format!("\"{design_id}\"")
}

impl Sqlite {
    pub async fn delete_job(&self, id: &str) -> StoreResult<JobDeletion> {
        let mut conn = self.write_connection().await?;
        let outcome = delete_job(&mut conn, id).await;
        conn.settle(outcome)
    }

    pub async fn delete_design(&self, id: &str) -> StoreResult<DesignDeletion> {
        let mut conn = self.write_connection().await?;
        let outcome = delete_design(&mut conn, id).await;
        conn.settle(outcome)
    }
}

async fn delete_job(conn: &mut SqliteConnection, id: &str) -> StoreResult<JobDeletion> {
    let mut tx = conn.begin().await?;
    let deleted = sqlx::query(
        "DELETE FROM jobs WHERE id = ? AND parent_id IS NULL \
           AND state IN ('succeeded', 'failed', 'cancelled') \
           AND NOT EXISTS (SELECT 1 FROM designs d WHERE d.source_job_id = jobs.id)",
    )
    .bind(id)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    let outcome = if deleted == 1 {
        JobDeletion::Deleted
    } else {
        let state: Option<String> =
            sqlx::query_scalar("SELECT state FROM jobs WHERE id = ? AND parent_id IS NULL")
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?;
        match state.map(JobState::try_from).transpose() {
            Err(e) => return Err(super::StoreError::Corrupt(e.to_string())),
            Ok(None) => JobDeletion::NotFound,
            Ok(Some(state)) if !state.is_terminal() => JobDeletion::Unfinished(state),
            Ok(Some(_)) => {
                let design: String = sqlx::query_scalar(
                    "SELECT id FROM designs WHERE source_job_id = ? ORDER BY seq LIMIT 1",
                )
                .bind(id)
                .fetch_one(&mut *tx)
                .await?;
                JobDeletion::SourceOf(design)
            }
        }
    };
    tx.commit().await?;
    Ok(outcome)
}

async fn delete_design(conn: &mut SqliteConnection, id: &str) -> StoreResult<DesignDeletion> {
    let mut tx = conn.begin().await?;
    let deleted = sqlx::query(
        "DELETE FROM designs WHERE id = ? AND NOT EXISTS ( \
             SELECT 1 FROM jobs j WHERE j.design_id = designs.id OR instr(j.request, ?) > 0)",
    )
    .bind(id)
    .bind(quoted(id))
    .execute(&mut *tx)
    .await?
    .rows_affected();
    let exists: Option<i64> = sqlx::query_scalar("SELECT 1 FROM designs WHERE id = ?")
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
    let outcome = if deleted == 1 {
        DesignDeletion::Deleted
    } else if exists.is_none() {
        DesignDeletion::NotFound
    } else {
        let user: String = sqlx::query_scalar(
            "SELECT COALESCE(parent_id, id) FROM jobs \
             WHERE design_id = ? OR instr(request, ?) > 0 ORDER BY seq LIMIT 1",
        )
        .bind(id)
        .bind(quoted(id))
        .fetch_one(&mut *tx)
        .await?;
        DesignDeletion::UsedBy(user)
    };
    tx.commit().await?;
    Ok(outcome)
}
