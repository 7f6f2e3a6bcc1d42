-- Version 5: one table of runs.
--
-- Plan jobs, studies and the runs of studies share one table, each with
-- its kind ('plan', 'study', 'study_run'), so one claim, one listing and
-- one retention pass serve them all. Rows keep their ids and take new
-- numbers in the order they were made (a study's runs right after it), so
-- listings keep their order; cursors handed out before are not kept.
-- A run's `turn` is the number of the request that made it (a study's
-- runs take their study's): claims go by turn, so the runs of a study run
-- before any later request is started.

-- A record that is not JSON is moved as it is (reading it stays an error
-- of its own), ordered as if made first.
CREATE FUNCTION pg_temp.made_at(record text) RETURNS text
LANGUAGE plpgsql IMMUTABLE AS $$
BEGIN
    RETURN record::json ->> 'created_at';
EXCEPTION WHEN others THEN
    RETURN NULL;
END
$$;

CREATE SEQUENCE run_numbers;

CREATE TABLE runs (
    seq bigint PRIMARY KEY,
    id text NOT NULL UNIQUE,
    kind text NOT NULL,
    status text NOT NULL,
    terrain text NOT NULL,
    finished_at text COLLATE "C",
    record text NOT NULL,
    result text,
    recipe text NOT NULL,
    owner text,
    study text,
    turn bigint NOT NULL DEFAULT 0
);
ALTER SEQUENCE run_numbers OWNED BY runs.seq;

INSERT INTO runs (seq, id, kind, status, terrain, finished_at, record, result, recipe,
                  owner, study)
SELECT row_number() OVER (ORDER BY made COLLATE "C" NULLS FIRST, late, old_seq), id, kind, status,
       terrain, finished_at, record, result, recipe, owner, study
FROM (
    SELECT id, CASE WHEN study IS NULL THEN 'plan' ELSE 'study_run' END AS kind, status,
           terrain, finished_at, record, result, recipe, owner, study,
           pg_temp.made_at(record) AS made, study IS NOT NULL AS late, seq AS old_seq
    FROM jobs
    UNION ALL
    SELECT id, 'study', status, terrain, finished_at, record, result, recipe, owner, NULL,
           pg_temp.made_at(record), false, seq
    FROM studies
) AS old;
UPDATE runs SET turn = coalesce(
    (SELECT s.seq FROM runs AS s WHERE s.id = runs.study AND s.kind = 'study'), seq);
SELECT setval('run_numbers', (SELECT coalesce(max(seq), 0) + 1 FROM runs), false);

-- Their sequences go with them (OWNED BY).
DROP TABLE jobs;
DROP TABLE studies;

CREATE INDEX runs_by_status ON runs (status, turn, seq);
CREATE INDEX runs_by_kind ON runs (kind, seq);
CREATE INDEX runs_by_finish ON runs (finished_at) WHERE finished_at IS NOT NULL;
CREATE INDEX runs_unfinished_by_terrain ON runs (terrain) WHERE status IN ('queued', 'running');
CREATE INDEX runs_by_owner ON runs (owner, seq) WHERE owner IS NOT NULL;
CREATE INDEX runs_by_study ON runs (study, seq) WHERE study IS NOT NULL;

DROP FUNCTION pg_temp.made_at(text);
