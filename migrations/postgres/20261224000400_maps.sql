-- Results of kind 'map' (issue 24), as the SQLite migration of the same name.

CREATE TABLE map_results (
    job_id        TEXT   PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt       BIGINT NOT NULL,
    speed_count   BIGINT NOT NULL,
    slice_count   BIGINT NOT NULL,
    axes          TEXT   NOT NULL,
    created_at    TEXT   NOT NULL
);

CREATE TABLE map_slices (
    job_id            TEXT   NOT NULL REFERENCES map_results(job_id) ON DELETE CASCADE,
    slice             BIGINT NOT NULL,
    oil_temperature_c DOUBLE PRECISION NOT NULL,
    supply_flow_l_min DOUBLE PRECISION NOT NULL,
    summary           TEXT   NOT NULL,
    PRIMARY KEY (job_id, slice)
);

CREATE TABLE map_points (
    job_id                   TEXT   NOT NULL REFERENCES map_results(job_id) ON DELETE CASCADE,
    slice                    BIGINT NOT NULL,
    idx                      BIGINT NOT NULL,
    speed_rpm                DOUBLE PRECISION NOT NULL,
    torque_total_nm          DOUBLE PRECISION NOT NULL,
    torque_viscous_nm        DOUBLE PRECISION NOT NULL,
    torque_film_nm           DOUBLE PRECISION NOT NULL,
    torque_two_phase_nm      DOUBLE PRECISION NOT NULL,
    torque_collision_nm      DOUBLE PRECISION NOT NULL,
    torque_collision_peak_nm DOUBLE PRECISION NOT NULL,
    power_loss_w             DOUBLE PRECISION NOT NULL,
    rupture_radius_mm        DOUBLE PRECISION NOT NULL,
    inlet_pressure_pa        DOUBLE PRECISION NOT NULL,
    air_fraction_outer       DOUBLE PRECISION NOT NULL,
    rim_approach_um          DOUBLE PRECISION NOT NULL,
    stability_margin_per_s   DOUBLE PRECISION NOT NULL,
    contact                  BIGINT NOT NULL CHECK (contact IN (0, 1)),
    k_zz_n_m                 DOUBLE PRECISION NOT NULL,
    c_zz_n_s_m               DOUBLE PRECISION NOT NULL,
    k_aa_nm_rad              DOUBLE PRECISION NOT NULL,
    c_aa_nm_s_rad            DOUBLE PRECISION NOT NULL,
    rub_solver               TEXT   NOT NULL
        CHECK (rub_solver IN ('none', 'steady_whirl', 'periodic_orbit', 'simulated')),
    PRIMARY KEY (job_id, slice, idx)
);
