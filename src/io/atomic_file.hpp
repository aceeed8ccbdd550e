#pragma once
// Every output file is written to a temporary name in the same folder and
// renamed into place, so a reader never sees a partial file.
#include <string>

namespace statlin {

void write_file_atomically(const std::string& path, const std::string& contents);

// Creates DIR (and parents); InputError naming it when that is impossible.
void ensure_directory(const std::string& dir);

}  // namespace statlin
