-- Version 4: studies fan out.
--
-- Each run of a study (algorithm × seed) is a job of its own, claimed by
-- any replica like a plan job; `study` is the id of the study it is a run
-- of (NULL for a plan job). Listings leave these jobs out; the study
-- reads its runs through this index.

ALTER TABLE jobs ADD COLUMN study text;
CREATE INDEX jobs_by_study ON jobs (study, seq) WHERE study IS NOT NULL;
