//! One test body, two backends: [`on_both_backends!`] runs each listed
//! `async fn name(db: FreshDatabase)` once on a fresh SQLite file and once on a fresh database
//! of a throwaway PostgreSQL server (which `wetclutch-pgtest` starts; without PostgreSQL
//! binaries the PostgreSQL run says `SKIPPED` loudly, and fails under `CI=true`).

use wetclutch::store::Store;

/// A new, empty database of one backend; it is removed when this is dropped.
pub struct FreshDatabase {
    pub url: String,
    _keep: Keep,
}

enum Keep {
    Sqlite(#[allow(dead_code)] tempfile::TempDir),
    Postgres(#[allow(dead_code)] wetclutch_pgtest::TestDatabase),
}

impl FreshDatabase {
    pub fn sqlite() -> FreshDatabase {
        let dir = tempfile::tempdir().expect("tempdir");
        FreshDatabase {
            url: format!("sqlite://{}", dir.path().join("test.db").display()),
            _keep: Keep::Sqlite(dir),
        }
    }

    /// `None` after a loud skip line when PostgreSQL is unavailable (not under `CI=true`).
    pub fn postgres(test: &str) -> Option<FreshDatabase> {
        let server = wetclutch_pgtest::shared_or_skip(test)?;
        let db = server.create_database().expect("create a test database");
        Some(FreshDatabase {
            url: db.url.clone(),
            _keep: Keep::Postgres(db),
        })
    }

    /// Evaluation parts still queued or running, read directly (the store leaves parts out
    /// of every count it gives).
    pub async fn live_parts(&self) -> i64 {
        use sqlx::Connection;
        const SQL: &str = "SELECT COUNT(*) FROM jobs WHERE parent_id IS NOT NULL \
                           AND state IN ('queued', 'running')";
        match self._keep {
            Keep::Sqlite(_) => {
                let mut conn = sqlx::SqliteConnection::connect(&self.url).await.unwrap();
                sqlx::query_scalar(SQL).fetch_one(&mut conn).await.unwrap()
            }
            Keep::Postgres(_) => {
                let mut conn = sqlx::PgConnection::connect(&self.url).await.unwrap();
                sqlx::query_scalar(SQL).fetch_one(&mut conn).await.unwrap()
            }
        }
    }

    /// The store on this database, migrated.
    pub async fn store(&self) -> Store {
        Store::open(&self.url, 2).await.expect("open the store")
    }
}

/// Runs each `async fn name(db: FreshDatabase)` of the calling module as `on_sqlite::name` and
/// `on_postgres::name`.
#[macro_export]
macro_rules! on_both_backends {
    ($($name:ident),* $(,)?) => {
        mod on_sqlite {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $name() {
                    super::$name($crate::backends::FreshDatabase::sqlite()).await;
                }
            )*
        }
        mod on_postgres {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $name() {
                    if let Some(db) = $crate::backends::FreshDatabase::postgres(stringify!($name)) {
                        super::$name(db).await;
                    }
                }
            )*
        }
    };
}
