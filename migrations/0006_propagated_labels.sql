-- Issue 18: a posture registered from its grey image alone gets a label map made by carrying
-- the reference's bones by their poses (the propagated segmentation), kept by content hash
-- like the uploads. An uploaded label map replaces it (the column is cleared).
ALTER TABLE postures ADD COLUMN propagated_sha256 TEXT REFERENCES files(sha256);
