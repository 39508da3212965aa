-- One optimisation on many workers (issue 13): an optimisation that needs a batch of true-model
-- evaluations stores the batch, enqueues it as part jobs (kind 'evaluation', parent_id the
-- optimisation) that any worker claims, and waits queued with pending_parts > 0, which no claim
-- takes. The last part's success brings pending_parts to 0 in its own transaction, and the
-- optimisation is claimable again; it then runs from the start with the stored results.
ALTER TABLE jobs ADD COLUMN parent_id TEXT REFERENCES jobs(id) ON DELETE CASCADE;
ALTER TABLE jobs ADD COLUMN pending_parts INTEGER NOT NULL DEFAULT 0;
CREATE INDEX jobs_parent ON jobs (parent_id) WHERE parent_id IS NOT NULL;

CREATE TABLE evaluation_batches (
    job_id        TEXT    NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    ordinal       INTEGER NOT NULL,
    batch         TEXT    NOT NULL,   -- the EvaluationBatch (JSON)
    part_count    INTEGER NOT NULL,
    parts_done    INTEGER NOT NULL DEFAULT 0,
    progress_from REAL    NOT NULL,   -- the optimisation's progress when the batch was asked for
    progress_to   REAL    NOT NULL,   -- … and once it is done
    message       TEXT    NOT NULL,   -- what the batch is, for the progress message
    created_at    TEXT    NOT NULL,
    PRIMARY KEY (job_id, ordinal)
);

CREATE TABLE evaluation_parts (
    job_id  TEXT    NOT NULL,
    ordinal INTEGER NOT NULL,
    start   INTEGER NOT NULL,         -- index in the batch of the part's first design
    part    TEXT    NOT NULL,         -- the BatchPart (JSON)
    PRIMARY KEY (job_id, ordinal, start),
    FOREIGN KEY (job_id, ordinal) REFERENCES evaluation_batches(job_id, ordinal) ON DELETE CASCADE
);
