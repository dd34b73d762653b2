-- Issue 16: registration run as Slurm array tasks. One row per task of a job handed to an
-- external executor: which posture it registers, from which point files, the array job of its
-- latest submission and how often it was submitted. The server, not the cluster, keeps this:
-- SQLite stays on the server's local disk, and a restarted server re-attaches to the arrays
-- named here instead of submitting them again.
CREATE TABLE executor_tasks (
  job_id        TEXT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  task          INTEGER NOT NULL,         -- the array index (SLURM_ARRAY_TASK_ID)
  posture       TEXT NOT NULL,
  inputs_key    TEXT NOT NULL,            -- the reference's and the posture's point files
  bones         TEXT NOT NULL,            -- the bones its result must pose: "MC2,PP2,..."
  external_id   TEXT,                     -- the array job id of the latest submission
  attempts      INTEGER NOT NULL DEFAULT 0,
  state         TEXT NOT NULL DEFAULT 'pending'
                CHECK (state IN ('pending', 'submitted', 'ingested', 'stale', 'abandoned')),
  updated_at    REAL NOT NULL,
  PRIMARY KEY (job_id, task)
) STRICT;
