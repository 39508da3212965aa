-- Named tokens (issue 25): each job and stored design records the name of the token that
-- submitted it. Forward-only. NULL: submitted without tokens, with an unnamed --api-token, or
-- before this migration. Evaluation parts keep NULL (they are the service's, not a caller's).
ALTER TABLE jobs ADD COLUMN submitted_by TEXT;
ALTER TABLE designs ADD COLUMN submitted_by TEXT;
-- Listings filtered by submitter (newest first) and the per-token queue quota.
CREATE INDEX jobs_submitted_by ON jobs (submitted_by, seq) WHERE submitted_by IS NOT NULL;
CREATE INDEX designs_submitted_by ON designs (submitted_by, seq) WHERE submitted_by IS NOT NULL;
