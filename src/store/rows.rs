//! Reading a result row of either backend: the few column types the store reads, so each
//! row's conversion to a record is written once for SQLite and PostgreSQL.

use sqlx::Row;

use super::StoreResult;

/// A row of either backend, read by column name.
pub(crate) trait StoreRow {
    fn text(&self, column: &str) -> StoreResult<String>;
    fn real(&self, column: &str) -> StoreResult<f64>;
    fn real_or_null(&self, column: &str) -> StoreResult<Option<f64>>;
    fn int(&self, column: &str) -> StoreResult<i64>;
    fn int_or_null(&self, column: &str) -> StoreResult<Option<i64>>;
}

macro_rules! store_row {
    ($row:ty) => {
        impl StoreRow for $row {
            fn text(&self, column: &str) -> StoreResult<String> {
                Ok(self.try_get(column)?)
            }
            fn real(&self, column: &str) -> StoreResult<f64> {
                Ok(self.try_get(column)?)
            }
            fn real_or_null(&self, column: &str) -> StoreResult<Option<f64>> {
                Ok(self.try_get(column)?)
            }
            fn int(&self, column: &str) -> StoreResult<i64> {
                Ok(self.try_get(column)?)
            }
            fn int_or_null(&self, column: &str) -> StoreResult<Option<i64>> {
                Ok(self.try_get(column)?)
            }
        }
    };
}

store_row!(sqlx::sqlite::SqliteRow);
store_row!(sqlx::postgres::PgRow);
