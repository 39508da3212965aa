//! PostgreSQL's deletions (the rules of [`crate::store::deletion`]). Each first locks its row `FOR UPDATE`: a concurrent insert that references the row
//! (a design saved from the job's front, a job naming the design) takes a key-share lock for
//! its foreign key, so one of the two waits for the other, and the references read after the
//! lock are every committed one.

use sqlx::{Connection, PgConnection};

use crate::store::deletion::{quoted, DesignDeletion, JobDeletion};
use crate::store::error::{StoreError, StoreResult};
use crate::store::jobs::JobState;
use crate::store::statements::TOP_LEVEL;

/// Deletes a finished job no saved design came from, after locking it.
pub(crate) async fn delete_job(conn: &mut PgConnection, id: &str) -> StoreResult<JobDeletion> {
    let mut tx = conn.begin().await?;
    let state: Option<String> = sqlx::query_scalar(&format!(
        "SELECT state FROM jobs WHERE id = $1 AND {TOP_LEVEL} FOR UPDATE"
    ))
    .bind(id)
    .fetch_optional(&mut *tx)
    .await?;
    let state = match state.map(JobState::try_from).transpose() {
        Err(e) => return Err(StoreError::Corrupt(e.to_string())),
        Ok(None) => return Ok(JobDeletion::NotFound),
        Ok(Some(state)) => state,
    };
    if !state.is_terminal() {
        return Ok(JobDeletion::Unfinished(state));
    }
    let design: Option<String> =
        sqlx::query_scalar("SELECT id FROM designs WHERE source_job_id = $1 ORDER BY seq LIMIT 1")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
    if let Some(design) = design {
        return Ok(JobDeletion::SourceOf(design));
    }
    sqlx::query("DELETE FROM jobs WHERE id = $1")
        .bind(id)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(JobDeletion::Deleted)
}

/// Deletes a design no job names, after locking it.
pub(crate) async fn delete_design(
    conn: &mut PgConnection,
    id: &str,
) -> StoreResult<DesignDeletion> {
    let mut tx = conn.begin().await?;
    let exists: Option<i32> = sqlx::query_scalar("SELECT 1 FROM designs WHERE id = $1 FOR UPDATE")
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
    if exists.is_none() {
        return Ok(DesignDeletion::NotFound);
    }
    let user: Option<String> = sqlx::query_scalar(
        "SELECT COALESCE(parent_id, id) FROM jobs \
             WHERE design_id = $1 OR strpos(request, $2) > 0 ORDER BY seq LIMIT 1",
    )
    .bind(id)
    .bind(quoted(id))
    .fetch_optional(&mut *tx)
    .await?;
    if let Some(job) = user {
        return Ok(DesignDeletion::UsedBy(job));
    }
    sqlx::query("DELETE FROM designs WHERE id = $1")
        .bind(id)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(DesignDeletion::Deleted)
}
