-- A front design saved twice is one stored design (issue 12). Forward-only.
--
-- Before this migration, saving the same front design twice stored two designs with the same
-- name, and the previous migration linked both to their optimisation. The oldest copy keeps the
-- link; the later copies stay as ordinary designs (their spec is complete without the job).
UPDATE designs SET source_job_id = NULL, source_front_index = NULL
WHERE source_job_id IS NOT NULL
  AND EXISTS (SELECT 1 FROM designs older
              WHERE older.source_job_id = designs.source_job_id
                AND older.source_front_index = designs.source_front_index
                AND older.seq < designs.seq);
CREATE UNIQUE INDEX designs_one_per_front_source
    ON designs (source_job_id, source_front_index) WHERE source_job_id IS NOT NULL;
