#include "ave/base/core/atomic_file.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <system_error>
#include <utility>

namespace ave::base::core {
namespace fs = std::filesystem;

namespace {

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

} // namespace

AtomicFile::AtomicFile(fs::path final_path) : final_(std::move(final_path)) {
  const std::string name = final_.string();
  if (final_.filename().empty()) throw OutputError(name, "the output path names no file");

  // Renaming over a device node or a directory would destroy it (we may run as root), so only
  // a missing file or a regular file may be replaced.
  std::error_code ec;
  const fs::file_status status = fs::status(final_, ec);
  if (!ec && fs::exists(status) && !fs::is_regular_file(status))
    throw OutputError(name, "exists and is not a regular file");

  const fs::path dir = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
  // A hidden name with the final name in it: easy to attribute, ignored by globbing for *.glb.
  // Built with append, not operator+: GCC 12 -O3 reports a false -Wrestrict on the latter.
  std::string temp_name(1, '.');
  temp_name.append(final_.filename().string()).append(".tmp-XXXXXX");
  std::string pattern = (dir / temp_name).string();
  fd_ = ::mkostemp(pattern.data(), O_CLOEXEC);
  if (fd_ < 0) {
    const int err = errno;
    throw OutputError(name, fmt::format("cannot create a temporary file in {}: {}", dir.string(),
                                        errno_text(err)));
  }
  temp_ = pattern;
  // mkstemp creates the file 0600; the world is meant to be read by other users and programs.
  if (::fchmod(fd_, 0644) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    ::unlink(temp_.c_str());
    throw OutputError(name, fmt::format("cannot set the file mode: {}", errno_text(err)));
  }
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !temp_.empty()) ::unlink(temp_.c_str());
}

void AtomicFile::write(const void* data, std::size_t size_bytes) {
  if (fd_ < 0) throw OutputError(final_.string(), "write after the file was closed");
  const auto* p = static_cast<const unsigned char*>(data);
  std::size_t left = size_bytes;
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      throw OutputError(final_.string(),
                        fmt::format("write failed after {} bytes: {}", bytes_written_, errno_text(err)));
    }
    if (n == 0) throw OutputError(final_.string(), "write made no progress");
    p += n;
    left -= static_cast<std::size_t>(n);
    bytes_written_ += static_cast<std::uint64_t>(n);
  }
}

void AtomicFile::commit() {
  const std::string name = final_.string();
  if (fd_ < 0 || committed_) throw OutputError(name, "commit of a closed file");
  // fsync before rename: otherwise a crash can leave the new name pointing at an empty file.
  if (::fsync(fd_) != 0) {
    const int err = errno;
    throw OutputError(name, fmt::format("fsync failed: {}", errno_text(err)));
  }
  const int fd = std::exchange(fd_, -1);
  if (::close(fd) != 0) {
    const int err = errno;
    throw OutputError(name, fmt::format("close failed: {}", errno_text(err)));
  }
  if (::rename(temp_.c_str(), final_.c_str()) != 0) {
    const int err = errno;
    throw OutputError(name, fmt::format("cannot rename {} to it: {}", temp_.string(), errno_text(err)));
  }
  committed_ = true;
  // The rename itself is durable only once the directory is synced. Some filesystems cannot
  // sync a directory (EINVAL); the file is complete under its name either way.
  const fs::path dir = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    const int rc = ::fsync(dir_fd);
    const int err = errno;
    ::close(dir_fd);
    if (rc != 0 && err != EINVAL)
      throw OutputError(name, fmt::format("fsync of directory {} failed: {}", dir.string(), errno_text(err)));
  }
}

AtomicFileStreamBuf::AtomicFileStreamBuf(AtomicFile& file, std::size_t buffer_bytes)
    : file_(file), buffer_(buffer_bytes > 0 ? buffer_bytes : 1) {
  setp(buffer_.data(), buffer_.data() + buffer_.size());
}

bool AtomicFileStreamBuf::flush_buffer() {
  if (error_) return false;
  const std::ptrdiff_t n = pptr() - pbase();
  if (n > 0) {
    try {
      file_.write(pbase(), static_cast<std::size_t>(n));
    } catch (...) {
      error_ = std::current_exception();
      return false;
    }
  }
  setp(buffer_.data(), buffer_.data() + buffer_.size());
  return true;
}

AtomicFileStreamBuf::int_type AtomicFileStreamBuf::overflow(int_type ch) {
  if (!flush_buffer()) return traits_type::eof();
  if (traits_type::eq_int_type(ch, traits_type::eof())) return traits_type::not_eof(ch);
  *pptr() = traits_type::to_char_type(ch);
  pbump(1);
  return ch;
}

std::streamsize AtomicFileStreamBuf::xsputn(const char* s, std::streamsize n) {
  if (error_) return 0;
  const std::streamsize room = epptr() - pptr();
  if (n <= room) {
    std::memcpy(pptr(), s, static_cast<std::size_t>(n));
    pbump(static_cast<int>(n));
    return n;
  }
  // Large blocks (the binary chunk) go straight to the file instead of through the buffer.
  if (!flush_buffer()) return 0;
  try {
    file_.write(s, static_cast<std::size_t>(n));
  } catch (...) {
    error_ = std::current_exception();
    return 0;
  }
  return n;
}

int AtomicFileStreamBuf::sync() { return flush_buffer() ? 0 : -1; }

void AtomicFileStreamBuf::finish() {
  flush_buffer();
  if (error_) std::rethrow_exception(error_);
}

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  AtomicFile file(path);
  file.write(bytes.data(), bytes.size());
  file.commit();
}

} // namespace ave::base::core
