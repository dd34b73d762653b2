// A Beast body for uploads: written to a file as it arrives and hashed (SHA-256) in the same
// pass, so an upload is read from the socket once and never read back. Written-back to disk
// as it goes (sync_file_range every 32 MiB), so the fsync before the upload is acknowledged
// has little left to do.
#pragma once

#include <fcntl.h>

#include <boost/beast/core/file.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/optional.hpp>
#include <memory>

#include "server/store/sha256.h"

namespace handkin {

struct HashingFileBody {
  struct value_type {
    boost::beast::file file;
    std::shared_ptr<Sha256> sha = std::make_shared<Sha256>();
    uint64_t size = 0;
    uint64_t synced = 0;  // bytes whose write-back has been started
    void open(const char* path, boost::beast::error_code& ec) {
      file.open(path, boost::beast::file_mode::write, ec);
    }
  };

  class reader {
   public:
    template <bool isRequest, class Fields>
    reader(boost::beast::http::header<isRequest, Fields>&, value_type& body) : body_(body) {}

    void init(const boost::optional<std::uint64_t>&, boost::beast::error_code& ec) { ec = {}; }

    template <class ConstBufferSequence>
    std::size_t put(const ConstBufferSequence& buffers, boost::beast::error_code& ec) {
      std::size_t n = 0;
      for (auto it = boost::asio::buffer_sequence_begin(buffers);
           it != boost::asio::buffer_sequence_end(buffers); ++it) {
        const boost::asio::const_buffer b = *it;
        const std::size_t written = body_.file.write(b.data(), b.size(), ec);
        if (ec) return n;
        body_.sha->Update(b.data(), written);
        body_.size += written;
        n += written;
      }
      constexpr uint64_t kChunk = uint64_t{32} << 20;
      if (body_.size - body_.synced >= kChunk) {
        ::sync_file_range(body_.file.native_handle(), static_cast<off64_t>(body_.synced),
                          static_cast<off64_t>(body_.size - body_.synced), SYNC_FILE_RANGE_WRITE);
        body_.synced = body_.size;
      }
      return n;
    }

    void finish(boost::beast::error_code& ec) { ec = {}; }

   private:
    value_type& body_;
  };
};

}  // namespace handkin
