//! One test body, two backends: [`on_both_backends!`] runs each listed `async fn(Store)` once
//! on a fresh SQLite file and once on a fresh database of a throwaway PostgreSQL server (which
//! `wetclutch-pgtest` starts; without PostgreSQL binaries the PostgreSQL run says `SKIPPED`
//! loudly, and fails under `CI=true`).

use wetclutch::store::Store;

/// What keeps a test's database alive while its store is open.
pub enum TestDatabase {
    Sqlite(#[allow(dead_code)] tempfile::TempDir),
    Postgres(#[allow(dead_code)] wetclutch_pgtest::TestDatabase),
}

/// The URL of a fresh SQLite database, and its directory.
pub fn sqlite_url() -> (TestDatabase, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let url = format!("sqlite://{}", dir.path().join("test.db").display());
    (TestDatabase::Sqlite(dir), url)
}

/// The URL of a fresh PostgreSQL database, or `None` after a loud skip line.
pub fn postgres_url(test: &str) -> Option<(TestDatabase, String)> {
    let server = wetclutch_pgtest::shared_or_skip(test)?;
    let db = server.create_database().expect("create a test database");
    let url = db.url.clone();
    Some((TestDatabase::Postgres(db), url))
}

pub async fn open(url: &str) -> Store {
    Store::open(url, 2).await.expect("open the store")
}

/// Runs each `async fn name(store: Store)` of the calling module as `on_sqlite::name` and
/// `on_postgres::name`.
#[macro_export]
macro_rules! on_both_backends {
    ($($name:ident),* $(,)?) => {
        mod on_sqlite {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $name() {
                    let (_db, url) = $crate::backends::sqlite_url();
                    super::$name($crate::backends::open(&url).await).await;
                }
            )*
        }
        mod on_postgres {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $name() {
                    let Some((_db, url)) = $crate::backends::postgres_url(stringify!($name)) else {
                        return;
                    };
                    super::$name($crate::backends::open(&url).await).await;
                }
            )*
        }
    };
}
