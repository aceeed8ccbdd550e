#pragma once
// Every output file is written to a temporary name in the same folder and
// renamed into place, so a reader never sees a partial file and a failed or
// interrupted write leaves the file as it was.
#include <string>

namespace statlin {

// OutputError naming `path` and the system's reason (ENOSPC, EFBIG, EACCES...)
// when the write fails; the temporary is removed and `path` is untouched.
void write_file_atomically(const std::string& path, const std::string& contents);

// Creates DIR (and parents); InputError naming it when that is impossible.
void ensure_directory(const std::string& dir);

}  // namespace statlin
