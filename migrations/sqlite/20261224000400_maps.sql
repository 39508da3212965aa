-- Results of kind 'map' (issue 24, docs/model.md §11), written with the job's success; a
-- retried job overwrites them. `map_results` holds the axes (`axes`: serde's rendering of the
-- speeds, temperatures and optional flows of report::map::MapResult) and the grid's size;
-- `map_slices` one row per (temperature, flow) slice, k = i_t · n_f + i_f, with its sweep
-- summary (`summary`: report::SummaryRecord as JSON); `map_points` one row per grid point,
-- the sweep point's columns as in `sweep_points`.

CREATE TABLE map_results (
    job_id        TEXT    PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt       INTEGER NOT NULL,
    speed_count   INTEGER NOT NULL,
    slice_count   INTEGER NOT NULL,
    axes          TEXT    NOT NULL,
    created_at    TEXT    NOT NULL
);

CREATE TABLE map_slices (
    job_id            TEXT    NOT NULL REFERENCES map_results(job_id) ON DELETE CASCADE,
    slice             INTEGER NOT NULL,
    oil_temperature_c REAL    NOT NULL,
    supply_flow_l_min REAL    NOT NULL,
    summary           TEXT    NOT NULL,
    PRIMARY KEY (job_id, slice)
) WITHOUT ROWID;

CREATE TABLE map_points (
    job_id                   TEXT    NOT NULL REFERENCES map_results(job_id) ON DELETE CASCADE,
    slice                    INTEGER NOT NULL,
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
    rub_solver               TEXT    NOT NULL
        CHECK (rub_solver IN ('none', 'steady_whirl', 'periodic_orbit', 'simulated')),
    PRIMARY KEY (job_id, slice, idx)
) WITHOUT ROWID;
