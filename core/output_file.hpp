// Output files, checked: a write that fails (a full disk, an I/O error) is an
// Error naming the file and the reason, never a silent loss before "wrote".
#pragma once

#include <cstdio>
#include <fstream>
#include <string>

namespace fmc {

// `path` opened for writing (truncated, or appended to: a resumed run); an
// Error naming it when it cannot be.
std::ofstream open_output(const std::string& path, bool append = false);

// Flushes `out`; an Error naming `path` when this or an earlier write failed.
void check_output(std::ostream& out, const std::string& path);
void check_output(std::FILE* file, const std::string& path);

// `text` as the whole of `path`, checked.
void write_output_file(const std::string& path, const std::string& text);

}  // namespace fmc
