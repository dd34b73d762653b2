-- Issue 20: whether a posture's label map was read with its hand's labels (an upload that gave
-- no labels= and no other=) and so is read again when they change - not told apart by
-- comparing texts, since a posture's own mapping may equal the hand's. Rows stored before:
-- as that comparison said.
ALTER TABLE postures ADD COLUMN labels_follow_hand INTEGER NOT NULL DEFAULT 1;
UPDATE postures SET labels_follow_hand =
  (COALESCE(label_mapping, '') =
   COALESCE((SELECT label_spec FROM hands WHERE hands.id = postures.hand_id), ''));
