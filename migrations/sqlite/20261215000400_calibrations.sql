-- Results of kind 'calibration' (issue 15), written with the job's success; a retried job
-- overwrites them. `result` is serde's rendering of wetclutch_calibrate::CalibrationResult
-- (fitted values, standard errors, correlations, residuals, warnings, curves); the CSV and SVG
-- of the fitted curves against the measurements are stored as rendered at completion.

CREATE TABLE calibration_results (
    job_id             TEXT    PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt            INTEGER NOT NULL,
    engine_evaluations INTEGER NOT NULL,
    result             TEXT    NOT NULL,    -- CalibrationResult (JSON)
    fit_csv            TEXT    NOT NULL,
    fit_svg            TEXT    NOT NULL,
    created_at         TEXT    NOT NULL
);
