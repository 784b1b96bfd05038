#pragma once
// Whether a path names a file the loaders can read whole: OBJ, MTL and image files alike.
#include <string>

namespace tr {

// Why `path` cannot be read as a `kind` file ("file not found", "is a directory, not an image",
// "is not a regular file": a FIFO, a terminal or /dev/zero would block or never end; or the
// system's reason, such as a directory on the way that may not be searched), or "" when it can be
// opened and read.
std::string unreadable_file_reason(const std::string& path, const char* kind);

}  // namespace tr
