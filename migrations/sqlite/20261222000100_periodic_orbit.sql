-- Model v4 (MODEL.md §5.3 step 3b): a point's collision torque may come from a periodic orbit
-- solved by shooting, `rub_solver = 'periodic_orbit'`. SQLite cannot change a column's CHECK,
-- so the points table is rebuilt with the wider one; its rows, key and reference are kept as
-- they were (nothing else references sweep_points).
CREATE TABLE sweep_points_v4 (
    job_id                   TEXT    NOT NULL REFERENCES sweep_results(job_id) ON DELETE CASCADE,
    idx                      INTEGER NOT NULL,
    speed_rpm                REAL    NOT NULL,
    torque_total_nm          REAL    NOT NULL,
    torque_viscous_nm        REAL    NOT NULL,
    torque_film_nm           REAL    NOT NULL,
    torque_two_phase_nm      REAL    NOT NULL,
    torque_collision_nm      REAL    NOT NULL,
    torque_collision_peak_nm REAL    NOT NULL,
    power_loss_w             REAL    NOT NULL,
    rupture_radius_mm        REAL    NOT NULL,
    inlet_pressure_pa        REAL    NOT NULL,
    air_fraction_outer       REAL    NOT NULL,
    rim_approach_um          REAL    NOT NULL,
    stability_margin_per_s   REAL    NOT NULL,
    contact                  INTEGER NOT NULL CHECK (contact IN (0, 1)),
    k_zz_n_m                 REAL    NOT NULL,
    c_zz_n_s_m               REAL    NOT NULL,
    k_aa_nm_rad              REAL    NOT NULL,
    c_aa_nm_s_rad            REAL    NOT NULL,
    rub_solver               TEXT    NOT NULL DEFAULT 'none'
        CHECK (rub_solver IN ('none', 'steady_whirl', 'periodic_orbit', 'simulated')),
    PRIMARY KEY (job_id, idx)
) WITHOUT ROWID;
INSERT INTO sweep_points_v4 SELECT
    job_id, idx, speed_rpm, torque_total_nm, torque_viscous_nm, torque_film_nm,
    torque_two_phase_nm, torque_collision_nm, torque_collision_peak_nm, power_loss_w,
    rupture_radius_mm, inlet_pressure_pa, air_fraction_outer, rim_approach_um,
    stability_margin_per_s, contact, k_zz_n_m, c_zz_n_s_m, k_aa_nm_rad, c_aa_nm_s_rad, rub_solver
    FROM sweep_points;
DROP TABLE sweep_points;
ALTER TABLE sweep_points_v4 RENAME TO sweep_points;
