-- Results of kind 'tolerance_study' (issue 23), as the SQLite migration of the same name.

CREATE TABLE tolerance_study_results (
    job_id      TEXT   PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    attempt     BIGINT NOT NULL,
    samples     BIGINT NOT NULL,
    sweeps      BIGINT NOT NULL,
    result      TEXT   NOT NULL,   -- ToleranceStudyResult (JSON)
    samples_csv TEXT   NOT NULL,
    created_at  TEXT   NOT NULL
);
