#include "file_source.hpp"

#include "crc32.hpp"
#include "byte_io.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/regular_file.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace ave::ingest::recording::detail {

FileSource::FileSource(const std::filesystem::path& path) : path_(path), name_(path.string()) {
  fd_ = base::core::open_regular_file(path_);  // a FIFO is refused, not waited on
  struct stat st{};
  ::fstat(fd_, &st);
  size_ = static_cast<std::uint64_t>(st.st_size);
}

FileSource::~FileSource() {
  if (fd_ >= 0) ::close(fd_);
}

FileSource::FileSource(FileSource&& other) noexcept
    : path_(std::move(other.path_)), name_(std::move(other.name_)), fd_(other.fd_), size_(other.size_) {
  other.fd_ = -1;
}

FileSource& FileSource::operator=(FileSource&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    name_ = std::move(other.name_);
    fd_ = other.fd_;
    size_ = other.size_;
    other.fd_ = -1;
  }
  return *this;
}

bool FileSource::read_at(std::uint64_t offset, std::uint64_t n, std::vector<std::uint8_t>& out) const {
  if (offset > size_ || n > size_ - offset) return false;
  out.resize(n);
  std::uint64_t done = 0;
  while (done < n) {
    const ssize_t r = ::pread(fd_, out.data() + done, n - done, static_cast<off_t>(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw base::core::InputError(name_, fmt::format("read at offset {} failed: {}", offset + done, std::strerror(errno)));
    if (r == 0) return false;  // the file shrank under us
    done += static_cast<std::uint64_t>(r);
  }
  return true;
}

FileSource::Read FileSource::read_record(std::uint64_t offset, RawRecord& rec, std::string& why,
                                         std::uint64_t max_record_bytes) const {
  if (offset == size_) return Read::eof;
  if (offset > size_ || size_ - offset < 9) {
    why = fmt::format("the record header at offset {} is cut off", offset);
    return Read::torn;
  }
  std::vector<std::uint8_t> head;
  if (!read_at(offset, 9, head)) {
    why = "cannot read the record header";
    return Read::torn;
  }
  const std::uint64_t len = load_le(head.data() + 1, 8);
  if (len > size_ - offset - 9) {
    why = fmt::format("record of type 0x{:02x} at offset {} declares {} bytes, only {} remain", head[0], offset, len,
                      size_ - offset - 9);
    return Read::torn;
  }
  if (len > max_record_bytes)
    throw base::core::InputError(name_, fmt::format("offset {}: record of {} bytes exceeds the limit of {}", offset, len,
                                        max_record_bytes));
  rec.op = static_cast<Opcode>(head[0]);
  rec.offset = offset;
  if (!read_at(offset + 9, len, rec.content)) {
    why = "cannot read the record";
    return Read::torn;
  }
  return Read::ok;
}

std::uint32_t LinearWalker::crc32_of(const std::vector<std::uint8_t>& v) { return crc32(v.data(), v.size()); }

} // namespace ave::ingest::recording::detail
