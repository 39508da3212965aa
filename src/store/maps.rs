//! Results of `map` jobs (docs/model.md §11): a row with the axes, one row per (temperature,
//! flow) slice with its sweep summary, and one row per grid point with the sweep point's
//! columns, so that every export (JSON, CSV, Modelica tables, the FMU's table) is read from the
//! same stored numbers.

use sqlx::FromRow;

use super::error::{StoreError, StoreResult};
use super::rows::StoreRow;
use super::statements::{
    binds, fetch_all, fetch_at_most_one, run, values_list, Bind, Statements, Transaction,
    Transactional,
};
use super::sweeps::{point_binds, POINT_COLUMNS, POINT_COLUMN_COUNT};
use crate::report::map::{MapResult, MapSlice};
use crate::report::{PointRecord, SummaryRecord};

/// The axes of a map as stored in `map_results.axes`.
#[derive(serde::Serialize, serde::Deserialize)]
struct Axes {
    speeds_rpm: Vec<f64>,
    oil_temperatures_c: Vec<f64>,
    supply_flows_l_min: Option<Vec<f64>>,
}

fn corrupt(e: impl std::fmt::Display) -> StoreError {
    StoreError::Corrupt(e.to_string())
}

/// Points per multi-row insert: 22 binds each, so 880 per statement, under SQLite's limit.
const POINTS_PER_INSERT: usize = 40;

/// Writes a map's results inside the caller's transaction, on either backend. A retried job
/// overwrites the results of an earlier attempt (the slices and points go with the row).
pub(super) async fn write_map_results(
    conn: &mut impl Statements,
    job_id: &str,
    attempt: i64,
    map: &MapResult,
) -> StoreResult<()> {
    run(
        conn,
        "DELETE FROM map_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?;
    let axes = serde_json::to_string(&Axes {
        speeds_rpm: map.speeds_rpm.clone(),
        oil_temperatures_c: map.oil_temperatures_c.clone(),
        supply_flows_l_min: map.supply_flows_l_min.clone(),
    })
    .map_err(corrupt)?;
    run(
        conn,
        "INSERT INTO map_results (job_id, attempt, speed_count, slice_count, axes, created_at) \
         VALUES ($1, $2, $3, $4, $5, {now})",
        binds![
            job_id,
            attempt,
            map.speeds_rpm.len() as i64,
            map.slices.len() as i64,
            &axes,
        ],
    )
    .await?;
    for (k, slice) in map.slices.iter().enumerate() {
        let summary = serde_json::to_string(&slice.summary).map_err(corrupt)?;
        run(
            conn,
            "INSERT INTO map_slices (job_id, slice, oil_temperature_c, supply_flow_l_min, summary) \
             VALUES ($1, $2, $3, $4, $5)",
            binds![
                job_id,
                k as i64,
                slice.oil_temperature_c,
                slice.supply_flow_l_min,
                &summary,
            ],
        )
        .await?;
        write_points(conn, job_id, k as i64, &slice.points).await?;
    }
    Ok(())
}

async fn write_points(
    conn: &mut impl Statements,
    job_id: &str,
    slice: i64,
    points: &[PointRecord],
) -> StoreResult<()> {
    for (chunk_no, chunk) in points.chunks(POINTS_PER_INSERT).enumerate() {
        let sql = format!(
            "INSERT INTO map_points (job_id, slice, idx, {POINT_COLUMNS}) VALUES {}",
            values_list(1, chunk.len(), 3 + POINT_COLUMN_COUNT)
        );
        let mut values: Vec<Bind<'_>> = Vec::with_capacity(chunk.len() * (3 + POINT_COLUMN_COUNT));
        for (i, p) in chunk.iter().enumerate() {
            values.extend_from_slice(binds![
                job_id,
                slice,
                (chunk_no * POINTS_PER_INSERT + i) as i64
            ]);
            values.extend(point_binds(p));
        }
        run(conn, &sql, &values).await?;
    }
    Ok(())
}

/// A `map_results` row.
struct StoredMap {
    speed_count: i64,
    slice_count: i64,
    axes: String,
}

impl<'r, R: StoreRow> FromRow<'r, R> for StoredMap {
    fn from_row(r: &'r R) -> sqlx::Result<Self> {
        Ok(StoredMap {
            speed_count: r.int("speed_count")?,
            slice_count: r.int("slice_count")?,
            axes: r.text("axes")?,
        })
    }
}

/// A `map_slices` row.
struct StoredSlice {
    oil_temperature_c: f64,
    supply_flow_l_min: f64,
    summary: String,
}

impl<'r, R: StoreRow> FromRow<'r, R> for StoredSlice {
    fn from_row(r: &'r R) -> sqlx::Result<Self> {
        Ok(StoredSlice {
            oil_temperature_c: r.real("oil_temperature_c")?,
            supply_flow_l_min: r.real("supply_flow_l_min")?,
            summary: r.text("summary")?,
        })
    }
}

/// The stored results of a map from one snapshot, checked complete, or `None` if it has none
/// (yet). Points are read with the sweep points' row conversion (the same columns).
pub(super) async fn get_map_result(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Option<MapResult>> {
    let mut tx = conn.snapshot().await?;
    let Some(stored) = fetch_at_most_one::<StoredMap, _>(
        &mut tx,
        "SELECT speed_count, slice_count, axes FROM map_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?
    else {
        return Ok(None);
    };
    let slices: Vec<StoredSlice> = fetch_all(
        &mut tx,
        "SELECT oil_temperature_c, supply_flow_l_min, summary FROM map_slices \
         WHERE job_id = $1 ORDER BY slice",
        binds![job_id],
    )
    .await?;
    let points: Vec<PointRecord> = fetch_all(
        &mut tx,
        "SELECT * FROM map_points WHERE job_id = $1 ORDER BY slice, idx",
        binds![job_id],
    )
    .await?;
    tx.commit().await?;
    let axes: Axes = serde_json::from_str(&stored.axes).map_err(corrupt)?;
    let n_s = stored.speed_count as usize;
    if slices.len() as i64 != stored.slice_count || points.len() != slices.len() * n_s {
        return Err(StoreError::Corrupt(format!(
            "map {job_id} has {} of its {} slices and {} of its {} points",
            slices.len(),
            stored.slice_count,
            points.len(),
            stored.slice_count * stored.speed_count
        )));
    }
    let mut chunks = points.chunks(n_s.max(1));
    let mut out = Vec::with_capacity(slices.len());
    for s in slices {
        let summary: SummaryRecord = serde_json::from_str(&s.summary).map_err(corrupt)?;
        out.push(MapSlice {
            oil_temperature_c: s.oil_temperature_c,
            supply_flow_l_min: s.supply_flow_l_min,
            summary,
            points: chunks
                .next()
                .map(<[PointRecord]>::to_vec)
                .unwrap_or_default(),
        });
    }
    Ok(Some(MapResult {
        speeds_rpm: axes.speeds_rpm,
        oil_temperatures_c: axes.oil_temperatures_c,
        supply_flows_l_min: axes.supply_flows_l_min,
        slices: out,
    }))
}
