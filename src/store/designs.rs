//! Stored designs: a design with every default filled in, under a generated id.

use sqlx::FromRow;

use super::writes::returning_at_most_one;
use super::{Sqlite, StoreError, StoreResult, NOW};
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

impl Sqlite {
    pub async fn insert_design(
        &self,
        name: Option<&str>,
        design: &DesignSpec,
        submitted_by: Option<&str>,
    ) -> StoreResult<DesignRow> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = serde_json::to_string(design).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        let row = self
            .observed(returning_at_most_one(
                sqlx::query(&format!(
                    "INSERT INTO designs (id, name, spec, created_at, submitted_by) \
                     VALUES (?, ?, ?, {NOW}, ?) RETURNING *"
                ))
                .bind(&id)
                .bind(name)
                .bind(spec)
                .bind(submitted_by),
                self.writer(),
            ))
            .await?
            .ok_or_else(|| StoreError::Corrupt("an insert returned no row".into()))?;
        Ok(DesignRow::from_row(&row)?)
    }

    /// Stores design `source.index` of an optimisation's final front, once: a second save of the
    /// same front design (even a concurrent one; the unique index decides) returns the first.
    pub async fn save_front_design(
        &self,
        name: &str,
        design: &DesignSpec,
        source: FrontDesignSource<'_>,
        submitted_by: Option<&str>,
    ) -> StoreResult<SavedFrontDesign> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = serde_json::to_string(design).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        let index = source.index as i64;
        let inserted = self
            .observed(returning_at_most_one(
                sqlx::query(&format!(
                    "INSERT INTO designs (id, name, spec, created_at, source_job_id, source_front_index, submitted_by) \
                     VALUES (?, ?, ?, {NOW}, ?, ?, ?) \
                     ON CONFLICT (source_job_id, source_front_index) WHERE source_job_id IS NOT NULL \
                     DO NOTHING RETURNING *"
                ))
                .bind(&id)
                .bind(name)
                .bind(spec)
                .bind(source.job_id)
                .bind(index)
                .bind(submitted_by),
                self.writer(),
            ))
            .await?;
        if let Some(row) = inserted {
            return Ok(SavedFrontDesign {
                row: DesignRow::from_row(&row)?,
                created: true,
            });
        }
        let row =
            sqlx::query("SELECT * FROM designs WHERE source_job_id = ? AND source_front_index = ?")
                .bind(source.job_id)
                .bind(index)
                .fetch_optional(self.writer())
                .await?
                .ok_or_else(|| {
                    StoreError::Corrupt("a conflicting front design is not there".into())
                })?;
        Ok(SavedFrontDesign {
            row: DesignRow::from_row(&row)?,
            created: false,
        })
    }

    pub async fn get_design(&self, id: &str) -> StoreResult<Option<DesignRow>> {
        let row = sqlx::query("SELECT * FROM designs WHERE id = ?")
            .bind(id)
            .fetch_optional(self.reader())
            .await?;
        Ok(row.as_ref().map(DesignRow::from_row).transpose()?)
    }

    /// Newest first; `before_seq` is the cursor (exclusive).
    pub async fn list_designs(
        &self,
        limit: u32,
        before_seq: Option<i64>,
        submitted_by: Option<&str>,
    ) -> StoreResult<Vec<DesignRow>> {
        let rows = sqlx::query(
            "SELECT * FROM designs WHERE seq < ? AND (? IS NULL OR submitted_by = ?) \
             ORDER BY seq DESC LIMIT ?",
        )
        .bind(before_seq.unwrap_or(i64::MAX))
        .bind(submitted_by)
        .bind(submitted_by)
        .bind(i64::from(limit))
        .fetch_all(self.reader())
        .await?;
        Ok(rows
            .iter()
            .map(DesignRow::from_row)
            .collect::<Result<_, _>>()?)
    }
}
