-- The PostgreSQL schema of wetclutch: the same tables, columns and constraints as the SQLite
-- schema after its migrations up to 20261216000100, in PostgreSQL's types. Integers are BIGINT
-- and reals DOUBLE PRECISION (Rust's i64 and f64), timestamps are RFC 3339 text as on SQLite
-- (so every API answer is byte-identical across backends), and the JSON artefacts are text,
-- kept exactly as written.

-- Current time as RFC 3339 UTC with milliseconds: SQLite's strftime('%Y-%m-%dT%H:%M:%fZ','now'),
-- like it constant within a statement.
CREATE FUNCTION wetclutch_now() RETURNS text LANGUAGE sql STABLE AS $$
    SELECT to_char(statement_timestamp() AT TIME ZONE 'UTC', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"')
$$;

-- The lease clock [Unix ms]: the server's, so that nodes whose clocks disagree agree on leases.
CREATE FUNCTION wetclutch_now_ms() RETURNS bigint LANGUAGE sql STABLE AS $$
    SELECT (extract(epoch FROM statement_timestamp()) * 1000)::bigint
$$;

CREATE TABLE designs (
    seq                BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    id                 TEXT   NOT NULL UNIQUE,
    name               TEXT,
    spec               JSON   NOT NULL,     -- the design with every default filled in, verbatim
    created_at         TEXT   NOT NULL,
    source_job_id      TEXT,                -- the optimisation a saved front design came from
    source_front_index BIGINT
);

CREATE TABLE jobs (
    seq              BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    id               TEXT    NOT NULL UNIQUE,
    kind             TEXT    NOT NULL,
    state            TEXT    NOT NULL
                     CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    priority         BIGINT  NOT NULL DEFAULT 0,
    request          TEXT    NOT NULL,    -- normalised request of this kind (JSON)
    design_id        TEXT    REFERENCES designs(id),
    progress         DOUBLE PRECISION NOT NULL DEFAULT 0,
    progress_message TEXT    NOT NULL DEFAULT '',
    attempt          BIGINT  NOT NULL DEFAULT 0,
    max_attempts     BIGINT  NOT NULL DEFAULT 3,
    lease_owner      TEXT,
    lease_until      BIGINT,              -- Unix ms
    cancel_requested BOOLEAN NOT NULL DEFAULT FALSE,
    error            TEXT,                -- {"message": …, "errors": [{field, message}]} (JSON)
    idempotency_key  TEXT    UNIQUE,
    created_at       TEXT    NOT NULL,
    started_at       TEXT,
    finished_at      TEXT,
    updated_at       TEXT    NOT NULL,
    request_id       TEXT,
    run_after        BIGINT,              -- Unix ms: not claimed before (retry backoff)
    -- An evaluation part's optimisation, and an optimisation's parts not yet done (it is not
    -- claimed while it has any): see the SQLite migration 20261216000100.
    parent_id        TEXT    REFERENCES jobs(id) ON DELETE CASCADE,
    pending_parts    BIGINT  NOT NULL DEFAULT 0
);

ALTER TABLE designs ADD FOREIGN KEY (source_job_id) REFERENCES jobs(id);
CREATE INDEX designs_source_job ON designs (source_job_id);
CREATE UNIQUE INDEX designs_one_per_front_source
    ON designs (source_job_id, source_front_index) WHERE source_job_id IS NOT NULL;

CREATE INDEX jobs_claim ON jobs (state, priority DESC, seq);
CREATE INDEX jobs_lease ON jobs (state, lease_until);
CREATE INDEX jobs_kind ON jobs (kind, seq);
CREATE INDEX jobs_parent ON jobs (parent_id) WHERE parent_id IS NOT NULL;

CREATE TABLE job_attempts (
    job_id      TEXT   NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    attempt     BIGINT NOT NULL,
    worker      TEXT   NOT NULL,
    started_at  TEXT   NOT NULL,
    finished_at TEXT,
    outcome     TEXT,                     -- succeeded | failed | cancelled | released | expired
    error       TEXT,
    PRIMARY KEY (job_id, attempt)
);

CREATE TABLE sweep_results (
    job_id                   TEXT   PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt                  BIGINT NOT NULL,
    point_count              BIGINT NOT NULL,
    peak_low_speed_torque_nm DOUBLE PRECISION NOT NULL,
    peak_low_speed_rpm       DOUBLE PRECISION NOT NULL,
    critical_rubbing_rpm     DOUBLE PRECISION,
    torque_at_max_speed_nm   DOUBLE PRECISION NOT NULL,
    mean_power_loss_w        DOUBLE PRECISION NOT NULL,
    contact_area_coefficient DOUBLE PRECISION NOT NULL,
    created_at               TEXT   NOT NULL,
    sustained_rubbing_rpm    DOUBLE PRECISION,
    contact_bands            TEXT   NOT NULL DEFAULT '[]'
);

CREATE TABLE sweep_points (
    job_id                   TEXT   NOT NULL REFERENCES sweep_results(job_id) ON DELETE CASCADE,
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
    rub_solver               TEXT   NOT NULL DEFAULT 'none'
                             CHECK (rub_solver IN ('none', 'steady_whirl', 'simulated')),
    PRIMARY KEY (job_id, idx)
);

CREATE TABLE optimization_results (
    job_id           TEXT   PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt          BIGINT NOT NULL,
    strategy         TEXT   NOT NULL CHECK (strategy IN ('sequential', 'joint')),
    mode             TEXT   NOT NULL CHECK (mode IN ('surrogate', 'direct')),
    seed             BIGINT NOT NULL,     -- the u64 seed by its bits
    true_evaluations BIGINT NOT NULL,
    stage_count      BIGINT NOT NULL,
    summary          TEXT   NOT NULL,     -- OptimizationSummary (JSON)
    knee             TEXT   NOT NULL,     -- the knee ParetoDesign (JSON)
    comparison       TEXT   NOT NULL,     -- ComparisonEntry list with curves (JSON)
    pareto_csv       TEXT   NOT NULL,
    pareto_svg       TEXT   NOT NULL,
    comparison_svg   TEXT   NOT NULL,
    created_at       TEXT   NOT NULL
);

CREATE TABLE optimization_stages (
    job_id                TEXT   NOT NULL REFERENCES optimization_results(job_id) ON DELETE CASCADE,
    idx                   BIGINT NOT NULL,
    name                  TEXT   NOT NULL,
    variables             TEXT   NOT NULL,
    samples               TEXT   NOT NULL,
    screened_out          BIGINT NOT NULL,
    sensitivity           TEXT   NOT NULL,
    surrogate             TEXT   NOT NULL,
    pareto                TEXT   NOT NULL,
    rejected              TEXT   NOT NULL DEFAULT '[]',
    history               TEXT   NOT NULL,
    hypervolume_reference TEXT   NOT NULL,
    scalarised            TEXT   NOT NULL,
    knee                  BIGINT,
    PRIMARY KEY (job_id, idx)
);

CREATE TABLE calibration_results (
    job_id             TEXT   PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt            BIGINT NOT NULL,
    engine_evaluations BIGINT NOT NULL,
    result             TEXT   NOT NULL,   -- CalibrationResult (JSON)
    fit_csv            TEXT   NOT NULL,
    fit_svg            TEXT   NOT NULL,
    created_at         TEXT   NOT NULL
);

CREATE TABLE evaluation_batches (
    job_id        TEXT   NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    ordinal       BIGINT NOT NULL,
    batch         TEXT   NOT NULL,
    part_count    BIGINT NOT NULL,
    parts_done    BIGINT NOT NULL DEFAULT 0,
    progress_from DOUBLE PRECISION NOT NULL,
    progress_to   DOUBLE PRECISION NOT NULL,
    message       TEXT   NOT NULL,
    created_at    TEXT   NOT NULL,
    PRIMARY KEY (job_id, ordinal)
);

CREATE TABLE evaluation_parts (
    job_id  TEXT   NOT NULL,
    ordinal BIGINT NOT NULL,
    start   BIGINT NOT NULL,
    part    TEXT   NOT NULL,
    PRIMARY KEY (job_id, ordinal, start),
    FOREIGN KEY (job_id, ordinal) REFERENCES evaluation_batches(job_id, ordinal) ON DELETE CASCADE
);

-- Change notifications, so no node polls for them (a slow poll stays as a safety net):
-- `wetclutch_job_changed` carries the id of every job inserted or updated (event streams on any
-- API node follow it), `wetclutch_job_queued` the kind of every job that becomes claimable (idle
-- workers on any node wake): queued and not waiting for evaluation parts. NOTIFY is delivered at commit, and only if the transaction commits.
CREATE FUNCTION wetclutch_notify_job() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    -- No event stream follows a part job (they are internal): only its optimisation's changes.
    IF NEW.parent_id IS NULL THEN
        PERFORM pg_notify('wetclutch_job_changed', NEW.id);
    END IF;
    IF NEW.state = 'queued' AND NEW.pending_parts = 0
       AND (TG_OP = 'INSERT' OR OLD.state <> 'queued' OR OLD.pending_parts <> 0) THEN
        PERFORM pg_notify('wetclutch_job_queued', NEW.kind);
    END IF;
    RETURN NULL;
END
$$;

CREATE TRIGGER jobs_notify AFTER INSERT OR UPDATE ON jobs
    FOR EACH ROW EXECUTE FUNCTION wetclutch_notify_job();
