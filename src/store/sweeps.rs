//! Results of `sweep` jobs: a summary row and one row per speed point (the CSV's columns), so a
//! curve can be queried and exported without re-running anything.

use sqlx::FromRow;

use super::error::{StoreError, StoreResult};
use super::rows::{corrupt, StoreRow};
use super::statements::{
    binds, fetch_all, fetch_at_most_one, run, values_list, Bind, Statements, Transaction,
    Transactional,
};
use crate::report::{
    ContactBandRecord, PointRecord, RubSolverCounts, RubSolverUsed, SummaryRecord, SweepReport,
};

/// Writes a sweep's results inside the caller's transaction, on either backend. A retried job
/// overwrites the results of an earlier attempt rather than adding to them.
pub(super) async fn write_sweep_results(
    conn: &mut impl Statements,
    job_id: &str,
    attempt: i64,
    report: &SweepReport,
) -> StoreResult<()> {
    run(
        conn,
        "DELETE FROM sweep_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?;
    let s = &report.summary;
    let bands =
        serde_json::to_string(&s.contact_bands).map_err(|e| StoreError::Corrupt(e.to_string()))?;
    run(
        conn,
        "INSERT INTO sweep_results (job_id, attempt, point_count, peak_low_speed_torque_nm, peak_low_speed_rpm, \
             critical_rubbing_rpm, sustained_rubbing_rpm, contact_bands, torque_at_max_speed_nm, mean_power_loss_w, \
             contact_area_coefficient, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, {now})",
        binds![
            job_id,
            attempt,
            report.points.len() as i64,
            s.peak_low_speed_torque_nm,
            s.peak_low_speed_rpm,
            s.critical_rubbing_rpm,
            s.sustained_rubbing_rpm,
            &bands,
            s.torque_at_max_speed_nm,
            s.mean_power_loss_w,
            s.contact_area_coefficient,
        ],
    )
    .await?;
    for (chunk_no, chunk) in report.points.chunks(POINTS_PER_INSERT).enumerate() {
        let sql = format!(
            "INSERT INTO sweep_points (job_id, idx, {POINT_COLUMNS}) VALUES {}",
            values_list(1, chunk.len(), 2 + POINT_COLUMN_COUNT)
        );
        let mut values: Vec<Bind<'_>> = Vec::with_capacity(chunk.len() * (2 + POINT_COLUMN_COUNT));
        for (i, p) in chunk.iter().enumerate() {
            values.extend_from_slice(binds![job_id, (chunk_no * POINTS_PER_INSERT + i) as i64]);
            values.extend(point_binds(p));
        }
        run(conn, &sql, &values).await?;
    }
    Ok(())
}

/// Points per multi-row insert: 21 binds each, so 840 per statement, under SQLite's limit.
const POINTS_PER_INSERT: usize = 40;

/// The columns of a stored speed point after its keys, in [`point_binds`]' order: the sweep
/// CSV's, shared by `sweep_points` and `map_points` (read back by `PointRecord`'s `FromRow`).
pub(super) const POINT_COLUMNS: &str = "speed_rpm, torque_total_nm, torque_viscous_nm, \
    torque_film_nm, torque_two_phase_nm, torque_collision_nm, torque_collision_peak_nm, \
    power_loss_w, rupture_radius_mm, inlet_pressure_pa, air_fraction_outer, rim_approach_um, \
    stability_margin_per_s, contact, k_zz_n_m, c_zz_n_s_m, k_aa_nm_rad, c_aa_nm_s_rad, rub_solver";
/// How many columns [`POINT_COLUMNS`] names.
pub(super) const POINT_COLUMN_COUNT: usize = 19;

/// A point's values in [`POINT_COLUMNS`]' order.
pub(super) fn point_binds(p: &PointRecord) -> [Bind<'_>; POINT_COLUMN_COUNT] {
    [
        Bind::from(p.speed_rpm),
        Bind::from(p.torque_total_nm),
        Bind::from(p.torque_viscous_nm),
        Bind::from(p.torque_film_nm),
        Bind::from(p.torque_two_phase_nm),
        Bind::from(p.torque_collision_nm),
        Bind::from(p.torque_collision_peak_nm),
        Bind::from(p.power_loss_w),
        Bind::from(p.rupture_radius_mm),
        Bind::from(p.inlet_pressure_pa),
        Bind::from(p.air_fraction_outer),
        Bind::from(p.rim_approach_um),
        Bind::from(p.stability_margin_per_s),
        Bind::from(i64::from(p.contact)),
        Bind::from(p.k_zz_n_m),
        Bind::from(p.c_zz_n_s_m),
        Bind::from(p.k_aa_nm_rad),
        Bind::from(p.c_aa_nm_s_rad),
        Bind::from(p.rub_solver.as_str()),
    ]
}

/// A `sweep_results` row: the summary (its per-path counts left for the points to give) and
/// how many points it has.
struct StoredSummary {
    point_count: i64,
    summary: SummaryRecord,
}

impl<'r, R: StoreRow> FromRow<'r, R> for StoredSummary {
    fn from_row(s: &'r R) -> sqlx::Result<Self> {
        Ok(StoredSummary {
            point_count: s.int("point_count")?,
            summary: SummaryRecord {
                peak_low_speed_torque_nm: s.real("peak_low_speed_torque_nm")?,
                peak_low_speed_rpm: s.real("peak_low_speed_rpm")?,
                critical_rubbing_rpm: s.real_or_null("critical_rubbing_rpm")?,
                sustained_rubbing_rpm: s.real_or_null("sustained_rubbing_rpm")?,
                contact_bands: serde_json::from_str::<Vec<ContactBandRecord>>(
                    &s.text("contact_bands")?,
                )
                .map_err(|e| corrupt("contact_bands", e))?,
                torque_at_max_speed_nm: s.real("torque_at_max_speed_nm")?,
                mean_power_loss_w: s.real("mean_power_loss_w")?,
                contact_area_coefficient: s.real("contact_area_coefficient")?,
                rub_solver_counts: RubSolverCounts::default(),
            },
        })
    }
}

/// A `sweep_points` row.
impl<'r, R: StoreRow> FromRow<'r, R> for PointRecord {
    fn from_row(r: &'r R) -> sqlx::Result<Self> {
        let rub_solver = r.text("rub_solver")?;
        let rub_solver = RubSolverUsed::from_name(&rub_solver)
            .ok_or_else(|| corrupt("rub_solver", format!("unknown rub_solver {rub_solver:?}")))?;
        Ok(PointRecord {
            speed_rpm: r.real("speed_rpm")?,
            torque_total_nm: r.real("torque_total_nm")?,
            torque_viscous_nm: r.real("torque_viscous_nm")?,
            torque_film_nm: r.real("torque_film_nm")?,
            torque_two_phase_nm: r.real("torque_two_phase_nm")?,
            torque_collision_nm: r.real("torque_collision_nm")?,
            torque_collision_peak_nm: r.real("torque_collision_peak_nm")?,
            power_loss_w: r.real("power_loss_w")?,
            rupture_radius_mm: r.real("rupture_radius_mm")?,
            inlet_pressure_pa: r.real("inlet_pressure_pa")?,
            air_fraction_outer: r.real("air_fraction_outer")?,
            rim_approach_um: r.real("rim_approach_um")?,
            stability_margin_per_s: r.real("stability_margin_per_s")?,
            contact: u8::from(r.int("contact")? != 0),
            k_zz_n_m: r.real("k_zz_n_m")?,
            c_zz_n_s_m: r.real("c_zz_n_s_m")?,
            k_aa_nm_rad: r.real("k_aa_nm_rad")?,
            c_aa_nm_s_rad: r.real("c_aa_nm_s_rad")?,
            rub_solver,
        })
    }
}

/// The stored results of a sweep job from one snapshot, checked complete, or `None` if it has
/// none (yet).
pub(super) async fn get_sweep_report(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Option<SweepReport>> {
    let mut tx = conn.snapshot().await?;
    let Some(stored) = fetch_at_most_one::<StoredSummary, _>(
        &mut tx,
        "SELECT * FROM sweep_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?
    else {
        return Ok(None);
    };
    let points: Vec<PointRecord> = fetch_all(
        &mut tx,
        "SELECT * FROM sweep_points WHERE job_id = $1 ORDER BY idx",
        binds![job_id],
    )
    .await?;
    tx.commit().await?;
    if points.len() as i64 != stored.point_count {
        return Err(StoreError::Corrupt(format!(
            "sweep {job_id} has {} of its {} points",
            points.len(),
            stored.point_count
        )));
    }
    Ok(Some(SweepReport {
        summary: SummaryRecord {
            rub_solver_counts: RubSolverCounts::of(&points),
            ..stored.summary
        },
        points,
    }))
}
