-- Results of kind 'tolerance_study' (issue 23, docs/model.md §10), written with the job's
-- success; a retried job overwrites them. `result` is serde's rendering of
-- report::tolerance_study::ToleranceStudyResult (the nominal sweep, the statistics of each
-- metric, the bands per speed, the Sobol' indices); `samples_csv` the samples table (one row
-- per sample: its inputs and metrics) as rendered at completion. The charts are drawn from
-- `result` when asked for.

CREATE TABLE tolerance_study_results (
    job_id      TEXT    PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt     INTEGER NOT NULL,
    samples     INTEGER NOT NULL,
    sweeps      INTEGER NOT NULL,
    result      TEXT    NOT NULL,    -- ToleranceStudyResult (JSON)
    samples_csv TEXT    NOT NULL,
    created_at  TEXT    NOT NULL
);
