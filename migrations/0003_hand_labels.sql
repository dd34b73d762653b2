-- Issue 20: a hand's label specification (core/hand/label_mapping.h's LabelSpec text, e.g.
-- "MC1:101,PP1:102;other=background"), used by every posture upload that gives none, and
-- the label table it was read from with its matches (JSON), to show back.
ALTER TABLE hands ADD COLUMN label_spec TEXT;
ALTER TABLE hands ADD COLUMN label_table TEXT;
