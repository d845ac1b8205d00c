#include "core/output_file.hpp"

#include <cerrno>
#include <cstring>

#include "core/error.hpp"

namespace fmc {
namespace {

[[noreturn]] void write_failed(const std::string& path, int error) {
  // An earlier buffered write may have failed with its errno long gone.
  throw Error(path + ": write failed (" +
              (error != 0 ? std::string(std::strerror(error)) : "a full disk or an I/O error") +
              ")");
}

}  // namespace

std::ofstream open_output(const std::string& path, bool append) {
  errno = 0;
  std::ofstream out(path, append ? std::ios::app : std::ios::out);
  if (!out)
    throw Error(path + ": cannot open for writing" +
                (errno != 0 ? " (" + std::string(std::strerror(errno)) + ")" : std::string()));
  return out;
}

void check_output(std::ostream& out, const std::string& path) {
  errno = 0;
  out.flush();
  if (!out) write_failed(path, errno);
}

void check_output(std::FILE* file, const std::string& path) {
  errno = 0;
  if (std::fflush(file) != 0 || std::ferror(file) != 0) write_failed(path, errno);
}

void write_output_file(const std::string& path, const std::string& text) {
  std::ofstream out = open_output(path);
  out << text;
  check_output(out, path);
}

}  // namespace fmc
