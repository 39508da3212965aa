-- Hardening (issue 5): the x-request-id of the request that created a job, so the job's log
-- lines can be linked to the submission. Forward-only; NULL for jobs created before it.
ALTER TABLE jobs ADD COLUMN request_id TEXT;
