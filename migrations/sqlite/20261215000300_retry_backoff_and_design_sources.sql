-- Service restructure (issue 11). Forward-only.
--
-- Retry backoff: a requeued job (a transient failure, or an expired lease) may not be claimed
-- before run_after (Unix milliseconds), so a job that kills its worker is not retried in the
-- same second. NULL: claimable now (every job queued before this migration).
ALTER TABLE jobs ADD COLUMN run_after INTEGER;

-- Saved front designs name the optimisation they came from by a foreign key, and the index of
-- the design in that run's final front, instead of by their display name. Designs saved before
-- this migration are linked by the name they were given then ("optimisation <job id> front
-- design <k>"); retention keeps an optimisation while a design refers to it.
ALTER TABLE designs ADD COLUMN source_job_id TEXT REFERENCES jobs(id);
ALTER TABLE designs ADD COLUMN source_front_index INTEGER;
UPDATE designs SET
    source_job_id = (SELECT j.id FROM jobs j
                     WHERE designs.name LIKE 'optimisation ' || j.id || ' front design %'),
    source_front_index = CAST(substr(name, length('optimisation ') + 36 + length(' front design ') + 1) AS INTEGER)
WHERE name LIKE 'optimisation % front design %'
  AND EXISTS (SELECT 1 FROM jobs j WHERE designs.name LIKE 'optimisation ' || j.id || ' front design %');
CREATE INDEX designs_source_job ON designs (source_job_id);
