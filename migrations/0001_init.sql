-- The service's first schema: users, hands, postures and their files, bone poses, jobs and
-- models. Large files live under the data directory by content hash (files.sha256); rows
-- hold metadata and results. Times are Unix seconds (REAL, sub-second).

CREATE TABLE users (
  id          TEXT PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE,
  token_hash  TEXT NOT NULL UNIQUE,        -- SHA-256 of the bearer token, hex; never the token
  is_admin    INTEGER NOT NULL DEFAULT 0 CHECK (is_admin IN (0, 1)),
  created_at  REAL NOT NULL
) STRICT;

CREATE TABLE hands (
  id                 TEXT PRIMARY KEY,
  owner_id           TEXT NOT NULL REFERENCES users(id),
  name               TEXT NOT NULL,
  description        TEXT NOT NULL DEFAULT '',
  reference_posture  TEXT,
  created_at         REAL NOT NULL
) STRICT;
CREATE INDEX hands_by_owner ON hands(owner_id, created_at);

-- Uploaded files, stored once under data/files/<sha256>.
CREATE TABLE files (
  sha256      TEXT PRIMARY KEY,
  size_bytes  INTEGER NOT NULL,
  created_at  REAL NOT NULL
) STRICT;

CREATE TABLE postures (
  hand_id        TEXT NOT NULL REFERENCES hands(id) ON DELETE CASCADE,
  name           TEXT NOT NULL,
  labels_sha256  TEXT REFERENCES files(sha256),
  image_sha256   TEXT REFERENCES files(sha256),
  label_mapping  TEXT,                      -- MC1:1,PP1:2,... or NULL for the default
  ingest         TEXT NOT NULL DEFAULT '{}', -- JSON: bones found, point counts, problems
  created_at     REAL NOT NULL,
  updated_at     REAL NOT NULL,
  PRIMARY KEY (hand_id, name)
) STRICT;

CREATE TABLE jobs (
  id                TEXT PRIMARY KEY,
  kind              TEXT NOT NULL,           -- registration, fit, ...
  owner_id          TEXT,
  hand_id           TEXT,
  params            TEXT NOT NULL DEFAULT '{}',
  state             TEXT NOT NULL DEFAULT 'queued'
                    CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  cancel_requested  INTEGER NOT NULL DEFAULT 0,
  progress_done     INTEGER NOT NULL DEFAULT 0,
  progress_total    INTEGER NOT NULL DEFAULT 0,
  message           TEXT NOT NULL DEFAULT '',
  attempts          INTEGER NOT NULL DEFAULT 0,
  max_attempts      INTEGER NOT NULL DEFAULT 3,
  lease_owner       TEXT,
  lease_expires_at  REAL,
  error             TEXT,                    -- JSON problem when failed
  result            TEXT,                    -- JSON when succeeded
  created_at        REAL NOT NULL,
  started_at        REAL,
  finished_at       REAL
) STRICT;
CREATE INDEX jobs_claimable ON jobs(state, created_at);
CREATE INDEX jobs_by_hand ON jobs(hand_id, created_at);

-- One row per (hand, posture, bone): written by the job that computed it, replaced (not
-- duplicated) when a job runs again.
CREATE TABLE poses (
  hand_id     TEXT NOT NULL REFERENCES hands(id) ON DELETE CASCADE,
  posture     TEXT NOT NULL,
  bone        TEXT NOT NULL,
  pose        TEXT NOT NULL,                 -- DESIGN.md's pose JSON
  job_id      TEXT,
  updated_at  REAL NOT NULL,
  PRIMARY KEY (hand_id, posture, bone)
) STRICT;

CREATE TABLE models (
  id          TEXT PRIMARY KEY,
  hand_id     TEXT NOT NULL REFERENCES hands(id) ON DELETE CASCADE,
  job_id      TEXT UNIQUE,                   -- one model per fit job, however often it ran
  request     TEXT NOT NULL,
  model       TEXT NOT NULL,                 -- DESIGN.md's model JSON
  created_at  REAL NOT NULL
) STRICT;
