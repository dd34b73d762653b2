// SHA-256 (OpenSSL), incremental: uploads are hashed while they stream to disk, tokens are
// stored only as their hash.
#pragma once

#include <memory>
#include <string>
#include <string_view>

namespace handkin {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void Update(std::string_view bytes);
  void Update(const void* data, size_t size);
  // Lower-case hex of the digest; the object is finished afterwards.
  std::string HexDigest();

  static std::string Of(std::string_view bytes);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// `bytes` cryptographically random bytes as lower-case hex (OpenSSL RAND_bytes).
std::string RandomHex(size_t bytes);

}  // namespace handkin
