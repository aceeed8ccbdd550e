#pragma once
// Every output file is written to a temporary name in the same folder and
// renamed into place, so a reader never sees a partial file and a failed or
// interrupted write leaves the file as it was.
#include <string>
#include <utility>
#include <vector>

namespace statlin {

// OutputError naming `path` and the system's reason (ENOSPC, EFBIG, EACCES...)
// when the write fails; the temporary is removed and `path` is untouched.
void write_file_atomically(const std::string& path, const std::string& contents);

// Several files that belong together (solution.json and trajectory.csv): every
// one is written to its temporary first, and only then are they renamed into
// place, so that a failed write (OutputError naming the file) leaves all of
// them as they were, not a new one beside an old one.
void write_files_atomically(const std::vector<std::pair<std::string, std::string>>& files);

// Creates DIR (and parents); InputError naming it when that is impossible.
void ensure_directory(const std::string& dir);

}  // namespace statlin
