//! Results of `sweep` jobs: a summary row and one row per speed point (the CSV's columns), so a
//! curve can be queried and exported without re-running anything.

use sqlx::{Row, SqliteConnection};

use super::{Store, StoreError, StoreResult, NOW};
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
    // Multi-row inserts of 40 points (19 columns + 2 keys = 21 binds each, under SQLite's limit).
    for (chunk_no, chunk) in report.points.chunks(40).enumerate() {
        let mut qb = sqlx::QueryBuilder::new(
            "INSERT INTO sweep_points (job_id, idx, speed_rpm, torque_total_nm, torque_viscous_nm, torque_film_nm, \
             torque_two_phase_nm, torque_collision_nm, torque_collision_peak_nm, power_loss_w, rupture_radius_mm, \
             inlet_pressure_pa, air_fraction_outer, rim_approach_um, stability_margin_per_s, contact, k_zz_n_m, \
             c_zz_n_s_m, k_aa_nm_rad, c_aa_nm_s_rad, rub_solver) ",
        );
        qb.push_values(chunk.iter().enumerate(), |mut b, (i, p)| {
            b.push_bind(job_id)
                .push_bind((chunk_no * 40 + i) as i64)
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
        });
        qb.build().execute(&mut *conn).await?;
    }
    Ok(())
}

fn point_from_row(r: &sqlx::sqlite::SqliteRow) -> StoreResult<PointRecord> {
    let contact: i64 = r.try_get("contact")?;
    let rub_solver: String = r.try_get("rub_solver")?;
    let rub_solver = RubSolverUsed::from_name(&rub_solver)
        .ok_or_else(|| StoreError::Corrupt(format!("unknown rub_solver {rub_solver:?}")))?;
    Ok(PointRecord {
        speed_rpm: r.try_get("speed_rpm")?,
        torque_total_nm: r.try_get("torque_total_nm")?,
        torque_viscous_nm: r.try_get("torque_viscous_nm")?,
        torque_film_nm: r.try_get("torque_film_nm")?,
        torque_two_phase_nm: r.try_get("torque_two_phase_nm")?,
        torque_collision_nm: r.try_get("torque_collision_nm")?,
        torque_collision_peak_nm: r.try_get("torque_collision_peak_nm")?,
        power_loss_w: r.try_get("power_loss_w")?,
        rupture_radius_mm: r.try_get("rupture_radius_mm")?,
        inlet_pressure_pa: r.try_get("inlet_pressure_pa")?,
        air_fraction_outer: r.try_get("air_fraction_outer")?,
        rim_approach_um: r.try_get("rim_approach_um")?,
        stability_margin_per_s: r.try_get("stability_margin_per_s")?,
        contact: u8::from(contact != 0),
        k_zz_n_m: r.try_get("k_zz_n_m")?,
        c_zz_n_s_m: r.try_get("c_zz_n_s_m")?,
        k_aa_nm_rad: r.try_get("k_aa_nm_rad")?,
        c_aa_nm_s_rad: r.try_get("c_aa_nm_s_rad")?,
        rub_solver,
    })
}

impl Store {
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
        let summary = SummaryRecord {
            peak_low_speed_torque_nm: s.try_get("peak_low_speed_torque_nm")?,
            peak_low_speed_rpm: s.try_get("peak_low_speed_rpm")?,
            critical_rubbing_rpm: s.try_get("critical_rubbing_rpm")?,
            sustained_rubbing_rpm: s.try_get("sustained_rubbing_rpm")?,
            contact_bands: serde_json::from_str::<Vec<ContactBandRecord>>(
                &s.try_get::<String, _>("contact_bands")?,
            )
            .map_err(|e| StoreError::Corrupt(format!("sweep {job_id} contact bands: {e}")))?,
            torque_at_max_speed_nm: s.try_get("torque_at_max_speed_nm")?,
            mean_power_loss_w: s.try_get("mean_power_loss_w")?,
            contact_area_coefficient: s.try_get("contact_area_coefficient")?,
        };
        let expected: i64 = s.try_get("point_count")?;
        let rows = sqlx::query("SELECT * FROM sweep_points WHERE job_id = ? ORDER BY idx")
            .bind(job_id)
            .fetch_all(&mut *conn)
            .await?;
        if rows.len() as i64 != expected {
            return Err(StoreError::Corrupt(format!(
                "sweep {job_id} has {} of its {expected} points",
                rows.len()
            )));
        }
        let points = rows
            .iter()
            .map(point_from_row)
            .collect::<StoreResult<Vec<_>>>()?;
        Ok(Some(SweepReport { summary, points }))
    }
}
