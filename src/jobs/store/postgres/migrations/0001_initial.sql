-- Version 1: what the SQLite store holds at its version 3.
--
-- Jobs, studies and recipes are JSON text exactly as the SQLite store
-- writes them (jsonb would reorder keys, reformat numbers and refuse
-- \u0000). A job's and a study's result has a column of its own, so
-- listings never read it. Timestamps are RFC 3339 UTC text, compared
-- byte by byte (COLLATE "C"), as the retention cut-offs are.
-- Ids come from sequences and are never reused; built-in and uploaded
-- terrains share one, as in SQLite.

CREATE SEQUENCE job_numbers;
CREATE SEQUENCE study_numbers;
CREATE SEQUENCE terrain_numbers;

CREATE TABLE jobs (
    seq bigint PRIMARY KEY,
    id text NOT NULL UNIQUE,
    status text NOT NULL,
    terrain text NOT NULL,
    finished_at text COLLATE "C",
    record text NOT NULL,
    result text,
    recipe text NOT NULL
);
ALTER SEQUENCE job_numbers OWNED BY jobs.seq;
CREATE INDEX jobs_by_status ON jobs (status, seq);
CREATE INDEX jobs_by_finish ON jobs (finished_at) WHERE finished_at IS NOT NULL;
CREATE INDEX jobs_unfinished_by_terrain ON jobs (terrain) WHERE status IN ('queued', 'running');

CREATE TABLE studies (
    seq bigint PRIMARY KEY,
    id text NOT NULL UNIQUE,
    status text NOT NULL,
    terrain text NOT NULL,
    finished_at text COLLATE "C",
    record text NOT NULL,
    result text,
    recipe text NOT NULL
);
ALTER SEQUENCE study_numbers OWNED BY studies.seq;
CREATE INDEX studies_by_status ON studies (status, seq);
CREATE INDEX studies_by_finish ON studies (finished_at) WHERE finished_at IS NOT NULL;
CREATE INDEX studies_unfinished_by_terrain ON studies (terrain) WHERE status IN ('queued', 'running');

-- Built-ins keep only their id and place (their heights come from the
-- code); uploads keep their metadata (meta, JSON) beside their heights
-- (little-endian f32) and the heights' size in bytes (the quota).
CREATE TABLE terrains (
    seq bigint PRIMARY KEY,
    id text NOT NULL UNIQUE,
    builtin boolean NOT NULL,
    created_at text NOT NULL,
    meta text NOT NULL,
    heights bytea,
    bytes bigint NOT NULL DEFAULT 0
);
ALTER SEQUENCE terrain_numbers OWNED BY terrains.seq;
-- Heights (up to 16 MB) compress poorly and are read whole: out of line,
-- uncompressed.
ALTER TABLE terrains ALTER COLUMN heights SET STORAGE EXTERNAL;

CREATE TABLE idempotency_keys (
    scope text NOT NULL,
    key text NOT NULL,
    fingerprint text NOT NULL,
    resource text NOT NULL,
    created_at text COLLATE "C" NOT NULL,
    PRIMARY KEY (scope, key)
);
CREATE INDEX keys_by_age ON idempotency_keys (created_at);

-- The webhook outbox: deliveries survive a restart, oldest first.
CREATE TABLE webhooks (
    seq bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    id text NOT NULL UNIQUE,
    url text NOT NULL,
    event text NOT NULL,
    body bytea NOT NULL,
    created_at text NOT NULL
);
