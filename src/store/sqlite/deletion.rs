//! SQLite's deletions (the rules of [`crate::store::deletion`]): each starts with its guarded
//! `DELETE`, so it holds the write lock from its first statement and the reason it reads for a
//! refusal is the state it refused.

use sqlx::{Connection, SqliteConnection};

use crate::store::deletion::{quoted, DesignDeletion, JobDeletion};
use crate::store::error::{StoreError, StoreResult};
use crate::store::jobs::JobState;
use crate::store::statements::TOP_LEVEL;

/// One transaction, starting with the guarded `DELETE`.
pub(crate) async fn delete_job(conn: &mut SqliteConnection, id: &str) -> StoreResult<JobDeletion> {
    let mut tx = conn.begin().await?;
    let deleted = sqlx::query(&format!(
        "DELETE FROM jobs WHERE id = ? AND {TOP_LEVEL} \
           AND state IN ('succeeded', 'failed', 'cancelled') \
           AND NOT EXISTS (SELECT 1 FROM designs d WHERE d.source_job_id = jobs.id)",
    ))
    .bind(id)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    let outcome = if deleted == 1 {
        JobDeletion::Deleted
    } else {
        let state: Option<String> = sqlx::query_scalar(&format!(
            "SELECT state FROM jobs WHERE id = ? AND {TOP_LEVEL}"
        ))
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
        match state.map(JobState::try_from).transpose() {
            Err(e) => return Err(StoreError::Corrupt(e.to_string())),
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

pub(crate) async fn delete_design(
    conn: &mut SqliteConnection,
    id: &str,
) -> StoreResult<DesignDeletion> {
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
