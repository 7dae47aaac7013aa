#pragma once
// Writing a file so that its final name only ever holds a complete file: the bytes go to a
// temporary file in the same directory (same filesystem, so the rename is atomic), which is
// flushed to disk and renamed over the final name on commit(). Without commit() the temporary
// file is removed, so an exception anywhere in the writer leaves neither a partial final file
// nor litter behind.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <streambuf>
#include <string_view>
#include <vector>

namespace ave::base::core {

class AtomicFile {
public:
  // Creates the temporary file next to `final_path`. Throws ave::base::core::OutputError naming `final_path`
  // when the directory is missing or unwritable, or when `final_path` exists and is not a regular
  // file (renaming over a device such as /dev/null or a directory must never happen).
  explicit AtomicFile(std::filesystem::path final_path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Appends `size_bytes` bytes. Throws ave::base::core::OutputError (disk full, file too large, I/O error).
  void write(const void* data, std::size_t size_bytes);

  // Flushes to disk (fsync), closes and renames to the final name, then syncs the directory.
  // Throws ave::base::core::OutputError; on failure the final name is left as it was.
  void commit();

  std::uint64_t bytes_written() const { return bytes_written_; }
  const std::filesystem::path& final_path() const { return final_; }

private:
  std::filesystem::path final_;
  std::filesystem::path temp_;
  int fd_ = -1;
  bool committed_ = false;
  std::uint64_t bytes_written_ = 0;
};

// A buffered std::streambuf over an AtomicFile, for serialisers that write to a std::ostream
// (tinygltf). A streambuf must not throw through the stream, so the first failure is kept and
// rethrown by finish(), which also flushes what is buffered.
class AtomicFileStreamBuf : public std::streambuf {
public:
  explicit AtomicFileStreamBuf(AtomicFile& file, std::size_t buffer_bytes = std::size_t{1} << 20);
  // Flushes the buffer; rethrows the first write failure (ave::base::core::OutputError).
  void finish();

protected:
  int_type overflow(int_type ch) override;
  std::streamsize xsputn(const char* s, std::streamsize n) override;
  int sync() override;

private:
  bool flush_buffer();

  AtomicFile& file_;
  std::vector<char> buffer_;
  std::exception_ptr error_;
};

// Writes `bytes` to `path` through an AtomicFile: all or nothing under the final name.
// Throws ave::base::core::OutputError naming `path`.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

} // namespace ave::base::core
