//! Results of `sweep` jobs: a summary row and one row per speed point (the CSV's columns), so a
//! curve can be queried and exported without re-running anything.

use super::rows::StoreRow;
use super::statements::{binds, run, values_list, Bind, Statements};
use super::{Sqlite, StoreError, StoreResult};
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
            "INSERT INTO sweep_points (job_id, idx, speed_rpm, torque_total_nm, torque_viscous_nm, torque_film_nm, \
             torque_two_phase_nm, torque_collision_nm, torque_collision_peak_nm, power_loss_w, rupture_radius_mm, \
             inlet_pressure_pa, air_fraction_outer, rim_approach_um, stability_margin_per_s, contact, k_zz_n_m, \
             c_zz_n_s_m, k_aa_nm_rad, c_aa_nm_s_rad, rub_solver) VALUES {}",
            values_list(1, chunk.len(), 21)
        );
        let mut values: Vec<Bind<'_>> = Vec::with_capacity(chunk.len() * 21);
        for (i, p) in chunk.iter().enumerate() {
            values.extend_from_slice(binds![
                job_id,
                (chunk_no * POINTS_PER_INSERT + i) as i64,
                p.speed_rpm,
                p.torque_total_nm,
                p.torque_viscous_nm,
                p.torque_film_nm,
                p.torque_two_phase_nm,
                p.torque_collision_nm,
                p.torque_collision_peak_nm,
                p.power_loss_w,
                p.rupture_radius_mm,
                p.inlet_pressure_pa,
                p.air_fraction_outer,
                p.rim_approach_um,
                p.stability_margin_per_s,
                i64::from(p.contact),
                p.k_zz_n_m,
                p.c_zz_n_s_m,
                p.k_aa_nm_rad,
                p.c_aa_nm_s_rad,
                p.rub_solver.as_str(),
            ]);
        }
        run(conn, &sql, &values).await?;
    }
    Ok(())
}

/// Points per multi-row insert: 21 binds each, so 840 per statement, under SQLite's limit.
const POINTS_PER_INSERT: usize = 40;

/// The summary of a `sweep_results` row; its per-path counts are those of the sweep's points.
pub(super) fn summary_from_row(
    s: &impl StoreRow,
    job_id: &str,
    points: &[PointRecord],
) -> StoreResult<SummaryRecord> {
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
        rub_solver_counts: RubSolverCounts::of(points),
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
    let points = points
        .iter()
        .map(point_from_row)
        .collect::<StoreResult<Vec<_>>>()?;
    Ok(SweepReport {
        summary: summary_from_row(summary, job_id, &points)?,
        points,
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
