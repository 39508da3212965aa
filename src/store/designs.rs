//! Stored designs: a design with every default filled in, under a generated id.

use sqlx::FromRow;

use super::writes::returning_at_most_one;
use super::{Store, StoreError, StoreResult, NOW};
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
}

/// Where a saved design came from: design `index` of the final front of optimisation `job_id`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrontDesignSource<'a> {
    pub job_id: &'a str,
    pub index: usize,
}

impl Store {
    pub async fn insert_design(
        &self,
        name: Option<&str>,
        design: &DesignSpec,
    ) -> StoreResult<DesignRow> {
        self.insert_design_from(name, design, None).await
    }

    /// Stores a design, recording the optimisation front it came from, if any.
    pub async fn insert_design_from(
        &self,
        name: Option<&str>,
        design: &DesignSpec,
        source: Option<FrontDesignSource<'_>>,
    ) -> StoreResult<DesignRow> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = serde_json::to_string(design).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        let row = self
            .observed(returning_at_most_one(
                sqlx::query(&format!(
                    "INSERT INTO designs (id, name, spec, created_at, source_job_id, source_front_index) \
                     VALUES (?, ?, ?, {NOW}, ?, ?) RETURNING *"
                ))
                .bind(&id)
                .bind(name)
                .bind(spec)
                .bind(source.map(|s| s.job_id))
                .bind(source.map(|s| s.index as i64)),
                self.writer(),
            ))
            .await?
            .ok_or_else(|| StoreError::Corrupt("an insert returned no row".into()))?;
        Ok(DesignRow::from_row(&row)?)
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
    ) -> StoreResult<Vec<DesignRow>> {
        let rows = sqlx::query("SELECT * FROM designs WHERE seq < ? ORDER BY seq DESC LIMIT ?")
            .bind(before_seq.unwrap_or(i64::MAX))
            .bind(i64::from(limit))
            .fetch_all(self.reader())
            .await?;
        Ok(rows
            .iter()
            .map(DesignRow::from_row)
            .collect::<Result<_, _>>()?)
    }
}
