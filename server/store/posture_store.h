// The postures table: a posture's label map, image and propagated label map (as content addresses
// into the file store), its label mapping and its ingest summary.
#pragma once

#include <vector>

#include "api/records.h"
#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

class PostureStore {
 public:
  explicit PostureStore(Database& db) : db_(db) {}

  // kNotFound "posture-not-found".
  StatusOr<Posture> Get(const std::string& hand, const std::string& name);
  // By name; up to `limit` from `offset`.
  StatusOr<std::vector<Posture>> List(const std::string& hand, int limit, int64_t offset);
  // Every posture of the hand that has a label map, by name.
  StatusOr<std::vector<Posture>> WithLabels(const std::string& hand);
  // Every posture of the hand that has an image and no label map (registered from the image
  // alone, issue 18), by name.
  StatusOr<std::vector<Posture>> ImageOnly(const std::string& hand);
  // Whether the posture exists and has a label map.
  StatusOr<bool> HasLabels(const std::string& hand, const std::string& name);

  // Sets the posture's label map (creating the posture), with its mapping and ingest summary;
  // a propagated label map it had is dropped (the upload replaces it).
  // `follows_hand`: read with the hand's labels (the upload named none), and so read again
  // when they change.
  Status PutLabels(const std::string& hand, const std::string& name, const std::string& sha256,
                   const std::optional<std::string>& mapping, bool follows_hand,
                   const std::string& ingest, double now);
  // Sets the posture's propagated label map (the reference's bones carried by the poses
  // registered into its image); ignored once the posture has a label map of its own.
  Status SetPropagated(const std::string& hand, const std::string& name, const std::string& sha256,
                       double now);
  // Drops the propagated label map of the posture (`name`), or of every posture of the hand:
  // it goes with the poses it was made from.
  Status ClearPropagated(const std::string& hand, const std::optional<std::string>& name,
                         double now);
  // Sets the posture's image (creating the posture).
  Status PutImage(const std::string& hand, const std::string& name, const std::string& sha256,
                  double now);
  // Sets the label specification the posture's label map is read with, and the ingest
  // summary read with it (a hand's new label table).
  Status SetLabelSpec(const std::string& hand, const std::string& name,
                      const std::optional<std::string>& spec, const std::string& ingest,
                      double now);
  // Records the ingest's point counts (JSON {bone: count}) in the posture's ingest summary.
  Status SetIngestedPoints(const std::string& hand, const std::string& name,
                           const std::string& counts, double now);

 private:
  Database& db_;
};

}  // namespace handkin
