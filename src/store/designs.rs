//! Stored designs: a design with every default filled in, under a generated id.

use sqlx::FromRow;

use super::error::{StoreError, StoreResult};
use super::statements::{binds, fetch_all, fetch_at_most_one, fetch_exactly_one, Transactional};
use super::writes::WriteOutcome;
use crate::schema::DesignSpec;

#[derive(Debug, Clone, FromRow)]
pub struct DesignRow {
    pub seq: i64,
    pub id: String,
    pub name: Option<String>,
    /// The `spec` column: the design with every default filled in (JSON).
    #[sqlx(rename = "spec", json)]
    pub design: DesignSpec,
    pub created_at: String,
    /// The name of the token that stored the design (`None` without a named token).
    pub submitted_by: Option<String>,
}

/// Where a saved design came from: design `index` of the final front of optimisation `job_id`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrontDesignSource<'a> {
    pub job_id: &'a str,
    pub index: usize,
}

/// A saved front design, and whether this call stored it.
#[derive(Debug, Clone)]
pub struct SavedFrontDesign {
    pub row: DesignRow,
    /// False when the same front design had been saved before: `row` is that design.
    pub created: bool,
}

/// An inserted design.
impl WriteOutcome for DesignRow {
    fn changed(&self) -> bool {
        true
    }
}

impl WriteOutcome for SavedFrontDesign {
    fn changed(&self) -> bool {
        self.created
    }
}

fn to_json(design: &DesignSpec) -> StoreResult<String> {
    serde_json::to_string(design).map_err(|e| StoreError::Corrupt(e.to_string()))
}

/// Stores a design under a new id.
pub(super) async fn insert_design(
    conn: &mut impl Transactional,
    name: Option<&str>,
    design: &DesignSpec,
    submitted_by: Option<&str>,
) -> StoreResult<DesignRow> {
    let id = uuid::Uuid::now_v7().to_string();
    fetch_exactly_one(
        conn,
        "INSERT INTO designs (id, name, spec, created_at, submitted_by) \
         VALUES ($1, $2, $3{json}, {now}, $4) RETURNING *",
        binds![&id, name, &to_json(design)?, submitted_by],
    )
    .await
}

/// Stores design `source.index` of an optimisation's final front, once: a second save of the
/// same front design (even a concurrent one; the unique index decides) returns the first.
pub(super) async fn save_front_design(
    conn: &mut impl Transactional,
    name: &str,
    design: &DesignSpec,
    source: FrontDesignSource<'_>,
    submitted_by: Option<&str>,
) -> StoreResult<SavedFrontDesign> {
    let id = uuid::Uuid::now_v7().to_string();
    let index = source.index as i64;
    let inserted: Option<DesignRow> = fetch_at_most_one(
        conn,
        "INSERT INTO designs (id, name, spec, created_at, source_job_id, source_front_index, submitted_by) \
         VALUES ($1, $2, $3{json}, {now}, $4, $5, $6) \
         ON CONFLICT (source_job_id, source_front_index) WHERE source_job_id IS NOT NULL \
         DO NOTHING RETURNING *",
        binds![&id, name, &to_json(design)?, source.job_id, index, submitted_by],
    )
    .await?;
    if let Some(row) = inserted {
        return Ok(SavedFrontDesign { row, created: true });
    }
    let row = fetch_at_most_one(
        conn,
        "SELECT * FROM designs WHERE source_job_id = $1 AND source_front_index = $2",
        binds![source.job_id, index],
    )
    .await?
    .ok_or_else(|| StoreError::Corrupt("a conflicting front design is not there".into()))?;
    Ok(SavedFrontDesign {
        row,
        created: false,
    })
}

pub(super) async fn get_design(
    conn: &mut impl Transactional,
    id: &str,
) -> StoreResult<Option<DesignRow>> {
    fetch_at_most_one(conn, "SELECT * FROM designs WHERE id = $1", binds![id]).await
}

/// Newest first; `before_seq` is the cursor (exclusive); only those `submitted_by` a token if
/// given.
pub(super) async fn list_designs(
    conn: &mut impl Transactional,
    limit: u32,
    before_seq: Option<i64>,
    submitted_by: Option<&str>,
) -> StoreResult<Vec<DesignRow>> {
    fetch_all(
        conn,
        "SELECT * FROM designs WHERE seq < $1 AND ($2 IS NULL OR submitted_by = $2) \
         ORDER BY seq DESC LIMIT $3",
        binds![
            before_seq.unwrap_or(i64::MAX),
            submitted_by,
            i64::from(limit)
        ],
    )
    .await
}
