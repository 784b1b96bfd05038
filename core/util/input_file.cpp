#include "util/input_file.h"

#include <filesystem>
#include <system_error>

namespace tr {

std::string unreadable_file_reason(const std::string& path, const char* kind) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  // A status that could not be had is "not found" only when that is what the system said (a
  // directory on the way without search permission had been reported as a missing file too).
  if (ec && ec != std::errc::no_such_file_or_directory && ec != std::errc::not_a_directory) return ec.message();
  if (!fs::exists(status)) return "file not found";
  if (fs::is_directory(status)) return std::string("is a directory, not ") + kind;
  if (!fs::is_regular_file(status)) return "is not a regular file";
  return {};
}

}  // namespace tr
