//! Reading a result row of either backend by column name: the few column types the store reads,
//! so a record whose columns are not its fields (a sweep point, a stage) is converted once for
//! SQLite and PostgreSQL, as a `FromRow` implementation over any row that is a [`StoreRow`].

use sqlx::Row;

/// A row of either backend, read by column name.
pub(crate) trait StoreRow: Row {
    fn text(&self, column: &str) -> sqlx::Result<String>;
    fn real(&self, column: &str) -> sqlx::Result<f64>;
    fn real_or_null(&self, column: &str) -> sqlx::Result<Option<f64>>;
    fn int(&self, column: &str) -> sqlx::Result<i64>;
    fn int_or_null(&self, column: &str) -> sqlx::Result<Option<i64>>;
}

macro_rules! store_row {
    ($row:ty) => {
        impl StoreRow for $row {
            fn text(&self, column: &str) -> sqlx::Result<String> {
                self.try_get(column)
            }
            fn real(&self, column: &str) -> sqlx::Result<f64> {
                self.try_get(column)
            }
            fn real_or_null(&self, column: &str) -> sqlx::Result<Option<f64>> {
                self.try_get(column)
            }
            fn int(&self, column: &str) -> sqlx::Result<i64> {
                self.try_get(column)
            }
            fn int_or_null(&self, column: &str) -> sqlx::Result<Option<i64>> {
                self.try_get(column)
            }
        }
    };
}

store_row!(sqlx::sqlite::SqliteRow);
store_row!(sqlx::postgres::PgRow);

/// A column whose stored text is not what it should be (unknown name, invalid JSON).
pub(crate) fn corrupt(column: &str, error: impl std::fmt::Display) -> sqlx::Error {
    sqlx::Error::ColumnDecode {
        index: column.to_string(),
        source: error.to_string().into(),
    }
}
