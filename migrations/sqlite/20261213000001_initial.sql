-- Designs, durable jobs and sweep results (issue 3). Forward-only.
-- Timestamps are RFC 3339 UTC text; leases are Unix milliseconds.

CREATE TABLE designs (
    seq        INTEGER PRIMARY KEY AUTOINCREMENT,
    id         TEXT    NOT NULL UNIQUE,
    name       TEXT,
    spec       TEXT    NOT NULL,          -- the design with every default filled in (JSON)
    created_at TEXT    NOT NULL
);

-- One table for every kind of job; kind-specific results live in their own tables.
CREATE TABLE jobs (
    seq              INTEGER PRIMARY KEY AUTOINCREMENT,
    id               TEXT    NOT NULL UNIQUE,
    kind             TEXT    NOT NULL,
    state            TEXT    NOT NULL
                     CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    priority         INTEGER NOT NULL DEFAULT 0,
    request          TEXT    NOT NULL,    -- normalised request of this kind (JSON)
    design_id        TEXT    REFERENCES designs(id),
    progress         REAL    NOT NULL DEFAULT 0,
    progress_message TEXT    NOT NULL DEFAULT '',
    attempt          INTEGER NOT NULL DEFAULT 0,
    max_attempts     INTEGER NOT NULL DEFAULT 3,
    lease_owner      TEXT,
    lease_until      INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    error            TEXT,                -- {"message": …, "errors": [{field, message}]} (JSON)
    idempotency_key  TEXT    UNIQUE,
    created_at       TEXT    NOT NULL,
    started_at       TEXT,
    finished_at      TEXT,
    updated_at       TEXT    NOT NULL
);

CREATE INDEX jobs_claim ON jobs (state, priority DESC, seq);
CREATE INDEX jobs_lease ON jobs (state, lease_until);
CREATE INDEX jobs_kind ON jobs (kind, seq);

-- Audit trail: one row per claim of a job.
CREATE TABLE job_attempts (
    job_id      TEXT    NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    attempt     INTEGER NOT NULL,
    worker      TEXT    NOT NULL,
    started_at  TEXT    NOT NULL,
    finished_at TEXT,
    outcome     TEXT,                     -- succeeded | failed | cancelled | released | expired
    error       TEXT,
    PRIMARY KEY (job_id, attempt)
);

-- Results of kind 'sweep': the summary, written with the job's success.
CREATE TABLE sweep_results (
    job_id                   TEXT    PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt                  INTEGER NOT NULL,
    point_count              INTEGER NOT NULL,
    peak_low_speed_torque_nm REAL    NOT NULL,
    peak_low_speed_rpm       REAL    NOT NULL,
    critical_rubbing_rpm     REAL,
    torque_at_max_speed_nm   REAL    NOT NULL,
    mean_power_loss_w        REAL    NOT NULL,
    contact_area_coefficient REAL    NOT NULL,
    created_at               TEXT    NOT NULL
);

-- One row per speed point, the CSV's columns in its units.
CREATE TABLE sweep_points (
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
    PRIMARY KEY (job_id, idx)
) WITHOUT ROWID;
