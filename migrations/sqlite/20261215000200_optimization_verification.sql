-- Model v3 (MODEL.md §7): a stage keeps the verified candidates that are not on its served
-- front, each with the reason (infeasible, dominated, invalid), and a stage whose verified
-- candidates are all infeasible has no knee (NULL). SQLite cannot drop a NOT NULL constraint,
-- so the table is rebuilt; stages stored before keep their rows with no rejected designs.
CREATE TABLE optimization_stages_v3 (
    job_id                TEXT    NOT NULL REFERENCES optimization_results(job_id) ON DELETE CASCADE,
    idx                   INTEGER NOT NULL,
    name                  TEXT    NOT NULL,
    variables             TEXT    NOT NULL,  -- names of the optimised variables (JSON)
    samples               TEXT    NOT NULL,  -- Latin-hypercube designs with true metrics (JSON)
    screened_out          INTEGER NOT NULL,
    sensitivity           TEXT    NOT NULL,  -- SRC and Spearman per output, or null (JSON)
    surrogate             TEXT    NOT NULL,  -- cross-validated quality per output, or null (JSON)
    pareto                TEXT    NOT NULL,  -- served front: verified, feasible, non-dominated (JSON)
    rejected              TEXT    NOT NULL DEFAULT '[]',  -- the other verified candidates (JSON)
    history               TEXT    NOT NULL,  -- per NSGA-II generation (JSON)
    hypervolume_reference TEXT    NOT NULL,  -- one value per minimised objective (JSON)
    scalarised            TEXT    NOT NULL,  -- island-GA optima (JSON)
    knee                  INTEGER,           -- index into pareto; NULL without a feasible design
    PRIMARY KEY (job_id, idx)
) WITHOUT ROWID;
INSERT INTO optimization_stages_v3 (job_id, idx, name, variables, samples, screened_out,
        sensitivity, surrogate, pareto, history, hypervolume_reference, scalarised, knee)
    SELECT job_id, idx, name, variables, samples, screened_out, sensitivity, surrogate, pareto,
           history, hypervolume_reference, scalarised, knee
    FROM optimization_stages;
DROP TABLE optimization_stages;
ALTER TABLE optimization_stages_v3 RENAME TO optimization_stages;
