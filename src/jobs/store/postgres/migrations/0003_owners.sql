-- Version 3: runs and terrains belong to the API key that made them.
--
-- The owner is the key's id (never the key); NULL for what was made
-- without keys. Listings and per-key quotas read one owner's rows through
-- these indexes. A terrain's owner is also in its `meta`, as in SQLite.

ALTER TABLE jobs ADD COLUMN owner text;
ALTER TABLE studies ADD COLUMN owner text;
ALTER TABLE terrains ADD COLUMN owner text;
CREATE INDEX jobs_by_owner ON jobs (owner, seq) WHERE owner IS NOT NULL;
CREATE INDEX studies_by_owner ON studies (owner, seq) WHERE owner IS NOT NULL;
CREATE INDEX terrains_by_owner ON terrains (owner, seq) WHERE owner IS NOT NULL;
