//! Stored designs: a design with every default filled in, under a generated id.

use sqlx::Row;

use super::writes::returning_at_most_one;
use super::{Store, StoreError, StoreResult, NOW};
use crate::schema::DesignSpec;

#[derive(Debug, Clone)]
pub struct DesignRow {
    pub seq: i64,
    pub id: String,
    pub name: Option<String>,
    pub design: DesignSpec,
    pub created_at: String,
}

fn from_row(row: &sqlx::sqlite::SqliteRow) -> StoreResult<DesignRow> {
    let spec: String = row.try_get("spec")?;
    Ok(DesignRow {
        seq: row.try_get("seq")?,
        id: row.try_get("id")?,
        name: row.try_get("name")?,
        design: serde_json::from_str(&spec)
            .map_err(|e| StoreError::Corrupt(format!("design spec: {e}")))?,
        created_at: row.try_get("created_at")?,
    })
}

impl Store {
    pub async fn insert_design(
        &self,
        name: Option<&str>,
        design: &DesignSpec,
    ) -> StoreResult<DesignRow> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = serde_json::to_string(design).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        let row = self
            .observed(returning_at_most_one(
                sqlx::query(&format!(
                    "INSERT INTO designs (id, name, spec, created_at) VALUES (?, ?, ?, {NOW}) RETURNING *"
                ))
                .bind(&id)
                .bind(name)
                .bind(spec),
                self.writer(),
            ))
            .await?
            .ok_or_else(|| StoreError::Corrupt("an insert returned no row".into()))?;
        from_row(&row)
    }

    pub async fn get_design(&self, id: &str) -> StoreResult<Option<DesignRow>> {
        let row = sqlx::query("SELECT * FROM designs WHERE id = ?")
            .bind(id)
            .fetch_optional(self.reader())
            .await?;
        row.as_ref().map(from_row).transpose()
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
        rows.iter().map(from_row).collect()
    }
}
