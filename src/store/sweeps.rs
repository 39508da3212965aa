//! Results of `sweep` jobs: a summary row and one row per speed point (the CSV's columns), so a
//! curve can be queried and exported without re-running anything.

use sqlx::SqliteConnection;

use super::rows::StoreRow;

use super::{Sqlite, StoreError, StoreResult, NOW};
use crate::report::{ContactBandRecord, PointRecord, RubSolverUsed, SummaryRecord, SweepReport};

/// Writes a sweep's results inside the caller's transaction. A retried job overwrites the
/// results of an earlier attempt rather than adding to them.
pub(super) async fn write_sweep_results(
    conn: &mut SqliteConnection,
    job_id: &str,
    attempt: i64,
    report: &SweepReport,
) -> StoreResult<()> {
    sqlx::query("DELETE FROM sweep_results WHERE job_id = ?")
        .bind(job_id)
        .execute(&mut *conn)
        .await?;
    let s = &report.summary;
    sqlx::query(&format!(
        "INSERT INTO sweep_results (job_id, attempt, point_count, peak_low_speed_torque_nm, peak_low_speed_rpm, \
             critical_rubbing_rpm, sustained_rubbing_rpm, contact_bands, torque_at_max_speed_nm, mean_power_loss_w, \
             contact_area_coefficient, created_at) \
         VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, {NOW})"
    ))
    .bind(job_id)
    .bind(attempt)
    .bind(report.points.len() as i64)
    .bind(s.peak_low_speed_torque_nm)
    .bind(s.peak_low_speed_rpm)
    .bind(s.critical_rubbing_rpm)
    .bind(s.sustained_rubbing_rpm)
    .bind(serde_json::to_string(&s.contact_bands).map_err(|e| StoreError::Corrupt(e.to_string()))?)
    .bind(s.torque_at_max_speed_nm)
    .bind(s.mean_power_loss_w)
    .bind(s.contact_area_coefficient)
    .execute(&mut *conn)
    .await?;
    for (chunk_no, chunk) in report.points.chunks(POINTS_PER_INSERT).enumerate() {
        let mut qb = sqlx::QueryBuilder::new(INSERT_POINTS);
        qb.push_values(chunk.iter().enumerate(), |b, (i, p)| {
            bind_point(b, job_id, (chunk_no * POINTS_PER_INSERT + i) as i64, p);
        });
        qb.build().execute(&mut *conn).await?;
    }
    Ok(())
}

/// Points per multi-row insert: 21 binds each, so 840 per statement, under SQLite's limit.
pub(super) const POINTS_PER_INSERT: usize = 40;

/// The head of a multi-row insert of points, valid on both backends.
pub(super) const INSERT_POINTS: &str =
    "INSERT INTO sweep_points (job_id, idx, speed_rpm, torque_total_nm, torque_viscous_nm, torque_film_nm, \
     torque_two_phase_nm, torque_collision_nm, torque_collision_peak_nm, power_loss_w, rupture_radius_mm, \
     inlet_pressure_pa, air_fraction_outer, rim_approach_um, stability_margin_per_s, contact, k_zz_n_m, \
     c_zz_n_s_m, k_aa_nm_rad, c_aa_nm_s_rad, rub_solver) ";

/// Binds one point's row, in the column order of [`INSERT_POINTS`].
pub(super) fn bind_point<'q, DB>(
    mut b: sqlx::query_builder::Separated<'_, 'q, DB, &'static str>,
    job_id: &'q str,
    idx: i64,
    p: &'q PointRecord,
) where
    DB: sqlx::Database,
    &'q str: sqlx::Encode<'q, DB> + sqlx::Type<DB>,
    i64: sqlx::Encode<'q, DB> + sqlx::Type<DB>,
    f64: sqlx::Encode<'q, DB> + sqlx::Type<DB>,
{
    b.push_bind(job_id)
        .push_bind(idx)
        .push_bind(p.speed_rpm)
        .push_bind(p.torque_total_nm)
        .push_bind(p.torque_viscous_nm)
        .push_bind(p.torque_film_nm)
        .push_bind(p.torque_two_phase_nm)
        .push_bind(p.torque_collision_nm)
        .push_bind(p.torque_collision_peak_nm)
        .push_bind(p.power_loss_w)
        .push_bind(p.rupture_radius_mm)
        .push_bind(p.inlet_pressure_pa)
        .push_bind(p.air_fraction_outer)
        .push_bind(p.rim_approach_um)
        .push_bind(p.stability_margin_per_s)
        .push_bind(i64::from(p.contact))
        .push_bind(p.k_zz_n_m)
        .push_bind(p.c_zz_n_s_m)
        .push_bind(p.k_aa_nm_rad)
        .push_bind(p.c_aa_nm_s_rad)
        .push_bind(p.rub_solver.as_str());
}

/// The summary of a `sweep_results` row.
pub(super) fn summary_from_row(s: &impl StoreRow, job_id: &str) -> StoreResult<SummaryRecord> {
    Ok(SummaryRecord {
        peak_low_speed_torque_nm: s.real("peak_low_speed_torque_nm")?,
        peak_low_speed_rpm: s.real("peak_low_speed_rpm")?,
        critical_rubbing_rpm: s.real_or_null("critical_rubbing_rpm")?,
        sustained_rubbing_rpm: s.real_or_null("sustained_rubbing_rpm")?,
        contact_bands: serde_json::from_str::<Vec<ContactBandRecord>>(&s.text("contact_bands")?)
            .map_err(|e| StoreError::Corrupt(format!("sweep {job_id} contact bands: {e}")))?,
        torque_at_max_speed_nm: s.real("torque_at_max_speed_nm")?,
        mean_power_loss_w: s.real("mean_power_loss_w")?,
        contact_area_coefficient: s.real("contact_area_coefficient")?,
    })
}

/// A report from its summary row and its point rows (in `idx` order), checked complete.
pub(super) fn report_from_rows<R: StoreRow>(
    job_id: &str,
    summary: &R,
    points: &[R],
) -> StoreResult<SweepReport> {
    let expected = summary.int("point_count")?;
    if points.len() as i64 != expected {
        return Err(StoreError::Corrupt(format!(
            "sweep {job_id} has {} of its {expected} points",
            points.len()
        )));
    }
    Ok(SweepReport {
        summary: summary_from_row(summary, job_id)?,
        points: points
            .iter()
            .map(point_from_row)
            .collect::<StoreResult<Vec<_>>>()?,
    })
}

fn point_from_row(r: &impl StoreRow) -> StoreResult<PointRecord> {
    let contact = r.int("contact")?;
    let rub_solver = r.text("rub_solver")?;
    let rub_solver = RubSolverUsed::from_name(&rub_solver)
        .ok_or_else(|| StoreError::Corrupt(format!("unknown rub_solver {rub_solver:?}")))?;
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
        contact: u8::from(contact != 0),
        k_zz_n_m: r.real("k_zz_n_m")?,
        c_zz_n_s_m: r.real("c_zz_n_s_m")?,
        k_aa_nm_rad: r.real("k_aa_nm_rad")?,
        c_aa_nm_s_rad: r.real("c_aa_nm_s_rad")?,
        rub_solver,
    })
}

impl Sqlite {
    /// The stored results of a sweep job, or `None` if it has none (yet).
    pub async fn get_sweep_report(&self, job_id: &str) -> StoreResult<Option<SweepReport>> {
        let mut conn = self.reader().acquire().await?;
        let Some(s) = sqlx::query("SELECT * FROM sweep_results WHERE job_id = ?")
            .bind(job_id)
            .fetch_optional(&mut *conn)
            .await?
        else {
            return Ok(None);
        };
        let rows = sqlx::query("SELECT * FROM sweep_points WHERE job_id = ? ORDER BY idx")
            .bind(job_id)
            .fetch_all(&mut *conn)
            .await?;
        report_from_rows(job_id, &s, &rows).map(Some)
    }
}
