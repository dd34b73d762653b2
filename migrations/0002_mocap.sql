-- Motion capture (issue 7): a hand's marker recording, the frames chosen as its postures and
-- the segment poses computed from it. One recording per hand; a new upload replaces it (models
-- already fitted to the old one keep their own copy of what they used).
CREATE TABLE mocap (
  hand_id     TEXT PRIMARY KEY REFERENCES hands(id) ON DELETE CASCADE,
  sha256      TEXT NOT NULL REFERENCES files(sha256),
  format      TEXT NOT NULL CHECK (format IN ('trc', 'csv')),
  params      TEXT NOT NULL,   -- JSON: reference, postures, markers as requested
  result      TEXT NOT NULL,   -- JSON: segments, postures, skipped, poses (pose JSON)
  created_at  REAL NOT NULL
) STRICT;
