-- Named tokens (issue 25), as the SQLite migration of the same name: each job and stored design
-- records the name of the token that submitted it. NULL: submitted without tokens, with an
-- unnamed --api-token, or before this migration; evaluation parts keep NULL.
ALTER TABLE jobs ADD COLUMN submitted_by TEXT;
ALTER TABLE designs ADD COLUMN submitted_by TEXT;
-- Listings filtered by submitter (newest first) and the per-token queue quota.
CREATE INDEX jobs_submitted_by ON jobs (submitted_by, seq) WHERE submitted_by IS NOT NULL;
CREATE INDEX designs_submitted_by ON designs (submitted_by, seq) WHERE submitted_by IS NOT NULL;
