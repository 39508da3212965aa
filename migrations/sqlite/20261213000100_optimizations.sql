-- Results of kind 'optimization' (issue 4), written with the job's success; a retried job
-- overwrites them. JSON columns hold serde's rendering of wetclutch_design's types (an infinite
-- crowding distance is null); the CSV and SVG artefacts are stored as rendered at completion.

CREATE TABLE optimization_results (
    job_id           TEXT    PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt          INTEGER NOT NULL,
    strategy         TEXT    NOT NULL CHECK (strategy IN ('sequential', 'joint')),
    mode             TEXT    NOT NULL CHECK (mode IN ('surrogate', 'direct')),
    seed             INTEGER NOT NULL,
    true_evaluations INTEGER NOT NULL,
    stage_count      INTEGER NOT NULL,
    summary          TEXT    NOT NULL,    -- OptimizationSummary (JSON)
    knee             TEXT    NOT NULL,    -- the knee ParetoDesign (JSON)
    comparison       TEXT    NOT NULL,    -- ComparisonEntry list with curves (JSON)
    pareto_csv       TEXT    NOT NULL,
    pareto_svg       TEXT    NOT NULL,
    comparison_svg   TEXT    NOT NULL,
    created_at       TEXT    NOT NULL
);

-- One row per pipeline stage (structure and profile, or joint), in run order.
CREATE TABLE optimization_stages (
    job_id                TEXT    NOT NULL REFERENCES optimization_results(job_id) ON DELETE CASCADE,
    idx                   INTEGER NOT NULL,
    name                  TEXT    NOT NULL,
    variables             TEXT    NOT NULL,  -- names of the optimised variables (JSON)
    samples               TEXT    NOT NULL,  -- Latin-hypercube designs with true metrics (JSON)
    screened_out          INTEGER NOT NULL,
    sensitivity           TEXT    NOT NULL,  -- SRC and Spearman per objective, or null (JSON)
    surrogate             TEXT    NOT NULL,  -- cross-validated quality, or null (JSON)
    pareto                TEXT    NOT NULL,  -- verified front (JSON)
    history               TEXT    NOT NULL,  -- per NSGA-II generation (JSON)
    hypervolume_reference TEXT    NOT NULL,  -- [T_s, T_high] (JSON)
    scalarised            TEXT    NOT NULL,  -- island-GA optima (JSON)
    knee                  INTEGER NOT NULL,
    PRIMARY KEY (job_id, idx)
) WITHOUT ROWID;
