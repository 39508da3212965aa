//! A database made by the migrations of the previous release opens and migrates under this
//! one, keeping its rows: the file is built here by applying exactly the migrations that
//! existed before the service restructure (all but the files added since), with rows written in
//! that schema, then opened with [`Store::open`]. The same for a PostgreSQL database of the
//! first PostgreSQL schema, before named tokens.

use std::path::Path;
use wetclutch::schema::JobKind;

use wetclutch::jobs::maintenance::cleaner::{self, CleanerConfig};
use wetclutch::store::jobs::JobState;
use wetclutch::store::Store;

/// The migrations added since the previous release.
const NEW_MIGRATIONS: [&str; 9] = [
    "20261215000300_retry_backoff_and_design_sources.sql",
    "20261215000310_one_design_per_front_source.sql",
    "20261215000400_calibrations.sql",
    "20261216000100_evaluation_fan_out.sql",
    "20261222000100_periodic_orbit.sql",
    "20261222000500_submitted_by.sql",
    "20261224000200_progress_detail.sql",
    "20261224000300_tolerance_studies.sql",
    "20261224000400_maps.sql",
];

/// The PostgreSQL migrations added since its first schema.
const NEW_POSTGRES_MIGRATIONS: [&str; 5] = [
    "20261222000100_periodic_orbit.sql",
    "20261222000500_submitted_by.sql",
    "20261224000200_progress_detail.sql",
    "20261224000300_tolerance_studies.sql",
    "20261224000400_maps.sql",
];

/// A directory in `dir` with the migrations of `from` but `new`.
fn migrations_before(dir: &Path, from: &str, new: &[&str]) -> std::path::PathBuf {
    let old = dir.join("old-migrations");
    std::fs::create_dir(&old).expect("dir");
    for entry in std::fs::read_dir(from).expect("migrations") {
        let path = entry.expect("entry").path();
        let name = path
            .file_name()
            .expect("name")
            .to_string_lossy()
            .to_string();
        if !new.contains(&name.as_str()) {
            std::fs::copy(&path, old.join(&name)).expect("copy");
        }
    }
    old
}

async fn old_database(dir: &Path) -> String {
    let old = migrations_before(dir, "migrations/sqlite", &NEW_MIGRATIONS);
    let copied = std::fs::read_dir(&old).expect("old migrations").count();
    assert_eq!(copied, 5, "the previous release had five migrations");
    let url = format!("sqlite://{}?mode=rwc", dir.join("old.db").display());
    let db = sqlx::sqlite::SqlitePoolOptions::new()
        .max_connections(1)
        .connect(&url)
        .await
        .expect("create");
    sqlx::migrate::Migrator::new(old.as_path())
        .await
        .expect("old migrator")
        .run(&db)
        .await
        .expect("old migrations");
    // Rows as the previous release wrote them: a plain design, a finished optimisation long
    // ago with a front design saved from it twice (linked only by its name then, and the old
    // binary stored a second copy), and a sweep still queued when the old binary stopped.
    for sql in [
        "INSERT INTO designs (id, name, spec, created_at) VALUES ('d-plain', 'mine', '{}', '2026-12-01T00:00:00.000Z')",
        "INSERT INTO jobs (id, kind, state, request, created_at, updated_at, finished_at) \
         VALUES ('0193b4f5-0000-7000-8000-000000000001', 'optimization', 'succeeded', '{}', \
                 '2000-01-01T00:00:00.000Z', '2000-01-01T00:00:00.000Z', '2000-01-01T00:00:00.000Z')",
        "INSERT INTO designs (id, name, spec, created_at) VALUES ('d-front', \
         'optimisation 0193b4f5-0000-7000-8000-000000000001 front design 3', '{}', '2026-12-02T00:00:00.000Z')",
        "INSERT INTO designs (id, name, spec, created_at) VALUES ('d-front-again', \
         'optimisation 0193b4f5-0000-7000-8000-000000000001 front design 3', '{}', '2026-12-02T00:00:01.000Z')",
        "INSERT INTO jobs (id, kind, state, request, created_at, updated_at, progress_message) \
         VALUES ('queued-sweep', 'sweep', 'queued', '{\"speeds_rpm\":[500]}', \
                 '2026-12-03T00:00:00.000Z', '2026-12-03T00:00:00.000Z', 'queued')",
        // A finished sweep of one point: its points table is rebuilt by the model-v4 migration.
        "INSERT INTO jobs (id, kind, state, request, created_at, updated_at, finished_at) \
         VALUES ('done-sweep', 'sweep', 'succeeded', '{\"speeds_rpm\":[4000]}', \
                 '2026-12-03T00:00:00.000Z', '2026-12-03T00:00:01.000Z', '2026-12-03T00:00:01.000Z')",
        "INSERT INTO sweep_results (job_id, attempt, point_count, peak_low_speed_torque_nm, \
         peak_low_speed_rpm, critical_rubbing_rpm, torque_at_max_speed_nm, mean_power_loss_w, \
         contact_area_coefficient, created_at, sustained_rubbing_rpm, contact_bands) \
         VALUES ('done-sweep', 1, 1, 4.22, 620, 3277, 1.2, 500, 0.9, '2026-12-03T00:00:01.000Z', \
                 3277, '[{\"from_rpm\":3277.0,\"to_rpm\":4000.0}]')",
        "INSERT INTO sweep_points VALUES ('done-sweep', 0, 4000, 1.2, 0.7, 0.6, 0.1, 0.5, 0.6, \
         502.6, 70, 0, 1, 210, -3, 1, 10, 20, 30, 40, 'steady_whirl')",
    ] {
        sqlx::query(sql).execute(&db).await.expect(sql);
    }
    db.close().await;
    format!("sqlite://{}", dir.join("old.db").display())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_database_of_the_previous_release_migrates_and_keeps_its_rows() {
    let dir = tempfile::tempdir().expect("tempdir");
    let url = old_database(dir.path()).await;
    let store = Store::open(&url, 1)
        .await
        .expect("the new binary opens the old file");

    let plain = store
        .get_design("d-plain")
        .await
        .expect("read")
        .expect("kept");
    assert_eq!(plain.name.as_deref(), Some("mine"));
    assert_eq!(plain.submitted_by, None, "no token is known for an old row");
    assert!(store.get_design("d-front").await.expect("read").is_some());

    // The saved front design now names its optimisation by key, with its front index.
    let db = crate::helpers::raw_db(&url).await;
    let (job, index): (Option<String>, Option<i64>) = sqlx::query_as(
        "SELECT source_job_id, source_front_index FROM designs WHERE id = 'd-front'",
    )
    .fetch_one(&db)
    .await
    .expect("front design");
    assert_eq!(job.as_deref(), Some("0193b4f5-0000-7000-8000-000000000001"));
    assert_eq!(index, Some(3));
    // The second copy is kept as an ordinary design: one stored design per front design.
    let again: (Option<String>, Option<i64>) = sqlx::query_as(
        "SELECT source_job_id, source_front_index FROM designs WHERE id = 'd-front-again'",
    )
    .fetch_one(&db)
    .await
    .expect("second copy kept");
    assert_eq!(again, (None, None));
    let plain_source: Option<String> =
        sqlx::query_scalar("SELECT source_job_id FROM designs WHERE id = 'd-plain'")
            .fetch_one(&db)
            .await
            .expect("plain design");
    assert_eq!(plain_source, None);

    // Retention keeps the old optimisation because of that key, not because of a name.
    let deleted = cleaner::run_once(&store, &CleanerConfig::retaining(30))
        .await
        .expect("clean");
    assert_eq!(deleted, 0);
    assert_eq!(
        store
            .get_job("0193b4f5-0000-7000-8000-000000000001")
            .await
            .expect("read")
            .expect("kept")
            .state,
        JobState::Succeeded
    );

    // The finished sweep reads back whole, its point's path kept through the rebuilt table.
    let report = store
        .get_sweep_report("done-sweep")
        .await
        .expect("read")
        .expect("kept");
    assert_eq!(report.points.len(), 1);
    assert_eq!(report.points[0].speed_rpm, 4000.0);
    assert_eq!(report.points[0].torque_collision_nm, 0.5);
    assert_eq!(report.points[0].rub_solver.as_str(), "steady_whirl");
    assert_eq!(report.summary.rub_solver_counts.steady_whirl, 1);
    assert_eq!(report.summary.sustained_rubbing_rpm, Some(3277.0));

    // The job queued under the old binary is claimable at once (no backoff was set for it).
    let claimed = store
        .claim(&[JobKind::Sweep], "w", 60_000)
        .await
        .expect("claim")
        .expect("the old queued job");
    assert_eq!(claimed.id, "queued-sweep");
    let old_job = store
        .get_job("queued-sweep")
        .await
        .expect("read")
        .expect("kept");
    assert_eq!(old_job.submitted_by, None);
    assert_eq!(claimed.request, "{\"speeds_rpm\":[500]}");
    store.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_postgres_database_before_named_tokens_migrates_and_keeps_its_rows() {
    let Some(db) = crate::backends::FreshDatabase::postgres("postgres_before_named_tokens") else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let old = migrations_before(dir.path(), "migrations/postgres", &NEW_POSTGRES_MIGRATIONS);
    let pool = sqlx::postgres::PgPoolOptions::new()
        .max_connections(1)
        .connect(&db.url)
        .await
        .expect("connect");
    sqlx::migrate::Migrator::new(old.as_path())
        .await
        .expect("old migrator")
        .run(&pool)
        .await
        .expect("old migrations");
    for sql in [
        "INSERT INTO designs (id, name, spec, created_at) VALUES ('d-old', 'mine', '{}', '2026-12-01T00:00:00.000Z')",
        "INSERT INTO jobs (id, kind, state, request, design_id, created_at, updated_at, finished_at) \
         VALUES ('j-old', 'sweep', 'succeeded', '{}', 'd-old', '2026-12-01T00:00:00.000Z', \
                 '2026-12-01T00:00:00.000Z', '2026-12-01T00:00:00.000Z')",
    ] {
        sqlx::query(sql).execute(&pool).await.expect(sql);
    }
    pool.close().await;
    let store = Store::open(&db.url, 1)
        .await
        .expect("the new binary migrates it");
    let design = store
        .get_design("d-old")
        .await
        .expect("read")
        .expect("kept");
    assert_eq!(
        (design.name.as_deref(), design.submitted_by),
        (Some("mine"), None)
    );
    let job = store.get_job("j-old").await.expect("read").expect("kept");
    assert_eq!(job.submitted_by, None);
    assert_eq!(job.design_id.as_deref(), Some("d-old"));
    store.close().await;
}
