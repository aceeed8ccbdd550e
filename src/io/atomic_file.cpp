#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "core/errors.hpp"

namespace statlin {

namespace {

// POSIX calls rather than a stream: a stream hides errno, and the message
// must say "No space left on device" or "File too large".
[[noreturn]] void fail(const std::string& path, const std::string& tmp, const char* what,
                       int error) {
  if (!tmp.empty()) ::unlink(tmp.c_str());
  throw OutputError(path + ": " + what + ": " + std::strerror(error));
}

std::string temporary_name(const std::string& path) {
  return path + ".tmp." + std::to_string(::getpid());
}

// `contents` into the temporary of `path`; OutputError naming `path` (the
// temporary removed) when that fails.
void write_temporary(const std::string& path, const std::string& contents) {
  const std::string tmp = temporary_name(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail(path, "", "cannot write", errno);
  const char* p = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      ::close(fd);
      fail(path, tmp, "write failed", error);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) fail(path, tmp, "write failed", errno);
}

void rename_into_place(const std::string& path) {
  const std::string tmp = temporary_name(path);
  if (::rename(tmp.c_str(), path.c_str()) != 0) fail(path, tmp, "cannot rename into place", errno);
}

}  // namespace

void write_file_atomically(const std::string& path, const std::string& contents) {
  write_temporary(path, contents);
  rename_into_place(path);
}

void write_files_atomically(const std::vector<std::pair<std::string, std::string>>& files) {
  std::size_t written = 0;
  try {
    for (; written < files.size(); ++written)
      write_temporary(files[written].first, files[written].second);
  } catch (const OutputError&) {
    for (std::size_t i = 0; i < written; ++i) ::unlink(temporary_name(files[i].first).c_str());
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      rename_into_place(files[i].first);
    } catch (const OutputError&) {
      for (std::size_t k = i + 1; k < files.size(); ++k)
        ::unlink(temporary_name(files[k].first).c_str());
      throw;
    }
  }
}

void ensure_directory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw InputError(dir + ": cannot create output directory");
}

}  // namespace statlin
