#include "present/png_writer.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

namespace tr {

namespace {

// Writes all of `bytes` to f and closes it (unless it is stdout); the errno of the first failure, or 0.
int write_and_close(std::FILE* f, const std::vector<unsigned char>& bytes) {
  int reason = 0;
  errno = 0;  // (a short write need not set it: an earlier call's error would be reported)
  if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fflush(f) != 0) reason = errno ? errno : EIO;
  if (f != stdout && std::fclose(f) != 0 && reason == 0) reason = errno ? errno : EIO;
  return reason;
}

[[noreturn]] void write_failed(const std::string& path, int reason) {
  throw std::runtime_error(path + ": cannot write PNG: " + std::strerror(reason));
}

// A new file in the directory of `path` for the PNG to be written into and then renamed over path,
// so that a failed write leaves what was there before. Its name is short whatever path's is (a
// name near NAME_MAX had no room for a suffix), and it has the permissions fopen would give path
// (0666 less the umask). nullptr (and no file) when none can be made there.
std::FILE* open_beside(const std::string& path, std::string& temp) {
  static std::atomic<unsigned> serial{0};
  std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (dir.empty()) dir = std::filesystem::path(".");
  for (int attempt = 0; attempt < 100; ++attempt) {
    temp = (dir / (".tilerast-" + std::to_string(::getpid()) + "-" + std::to_string(serial++) + ".tmp")).string();
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      if (std::FILE* f = ::fdopen(fd, "wb")) return f;
      ::close(fd);
      ::unlink(temp.c_str());
      return nullptr;
    }
    if (errno != EEXIST) return nullptr;
  }
  return nullptr;
}

// The whole of `bytes` as the file at path ("-": standard output). A regular file, or a path that
// names nothing yet, is replaced only once the new one is written whole, with the old one's owner
// and permissions; through a symbolic link, the file it names is the one replaced (the link stays).
// A file with several hard links is written in place.
// Anything else (a device such as /dev/full, a FIFO, a dangling link) is written in place, as
// fopen would, and never removed.
void write_file_whole(const std::string& path, const std::vector<unsigned char>& bytes) {
  // (Standard output's own file is written through stdout: opened again it would be truncated,
  // losing what stdout had written before, and renamed over it would leave stdout writing to a
  // file nobody can see.)
  if (writes_to_stdout(path)) {
    if (const int reason = write_and_close(stdout, bytes)) write_failed(path == "-" ? "standard output" : path, reason);
    return;
  }
  std::string target = path;
  struct stat st;
  bool exists = ::lstat(path.c_str(), &st) == 0;
  if (exists && S_ISLNK(st.st_mode)) {
    if (char* real = ::realpath(path.c_str(), nullptr)) {
      target = real;
      std::free(real);
      exists = ::stat(target.c_str(), &st) == 0;
    }
  }
  std::string temp;
  std::FILE* f = nullptr;
  // (A regular file this process may not write is left to fopen to refuse, not replaced; one with
  // other hard links is written in place, so that every name of it shows the new picture.)
  const bool replaceable = !exists || (S_ISREG(st.st_mode) && st.st_nlink == 1 && ::access(target.c_str(), W_OK) == 0);
  if (replaceable) {
    f = open_beside(target, temp);
    if (f && exists) {
      // The replaced file's owner (where this process may give it) and permissions, but never its
      // set-user-ID, set-group-ID or sticky bits: a picture is not a program.
      [[maybe_unused]] const int owned = ::fchown(::fileno(f), st.st_uid, st.st_gid);
      ::fchmod(::fileno(f), st.st_mode & 0777);
    }
  }
  const bool in_place = !f;
  if (in_place) {  // (or the directory has no room for a second file: then as fopen would)
    temp.clear();
    f = std::fopen(path.c_str(), "wb");
    if (!f) write_failed(path, errno);
  }
  int reason = write_and_close(f, bytes);
  if (!in_place) {
    if (reason == 0 && ::rename(temp.c_str(), target.c_str()) != 0) reason = errno;
    if (reason != 0) ::unlink(temp.c_str());
  } else if (reason != 0) {
    // No truncated PNG left behind, but only a regular file is removed: never a device such as
    // /dev/full, nor a symbolic link (is_regular_file follows one; lstat does not).
    struct stat now;
    if (::lstat(path.c_str(), &now) == 0 && S_ISREG(now.st_mode)) ::unlink(path.c_str());
  }
  if (reason != 0) write_failed(path, reason);
}

}  // namespace

bool writes_to_stdout(const std::string& path) {
  if (path == "-") return true;
  struct stat file, out;
  return ::stat(path.c_str(), &file) == 0 && ::fstat(STDOUT_FILENO, &out) == 0 && file.st_dev == out.st_dev &&
         file.st_ino == out.st_ino;
}

void write_png(const std::string& path, const ImageView& image) {
  if (!image.pixels || image.width <= 0 || image.height <= 0 || image.stride < image.width) {
    throw std::invalid_argument(path + ": cannot write PNG of an empty or malformed image");
  }
  // Unpacked explicitly rather than reinterpreted, so the byte order is right on any host.
  const std::size_t w = static_cast<std::size_t>(image.width), h = static_cast<std::size_t>(image.height);
  // stb_image_write sizes its rows (4 w bytes) and its filtered image ((4 w + 1) h) in int.
  if (w > (INT_MAX - 1) / 4 || (4 * w + 1) * h > INT_MAX) {
    throw std::invalid_argument(path + ": cannot write PNG of " + std::to_string(w) + "x" + std::to_string(h) +
                                " pixels (at most 2 GiB of rows)");
  }
  std::vector<unsigned char> bytes(w * h * 4);
  unsigned char* out = bytes.data();
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x, out += 4) {
      const uint32_t c = image.at(x, y);
      out[0] = static_cast<unsigned char>(red_of(c));
      out[1] = static_cast<unsigned char>(green_of(c));
      out[2] = static_cast<unsigned char>(blue_of(c));
      out[3] = static_cast<unsigned char>(c >> 24);
    }
  }
  // Encoded in memory, then written here, because stbi_write_png ignores what fwrite and fclose
  // report: onto a full disk (or /dev/full) it wrote a truncated file and said it had succeeded.
  struct Encoded {
    std::vector<unsigned char> bytes;
    bool out_of_memory = false;
  } png;
  auto append = [](void* context, void* data, int size) {
    auto* to = static_cast<Encoded*>(context);
    try {  // (nothing may be thrown through stb's C frames)
      to->bytes.insert(to->bytes.end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
    } catch (const std::bad_alloc&) {
      to->out_of_memory = true;
    }
  };
  if (!stbi_write_png_to_func(append, &png, image.width, image.height, 4, bytes.data(), image.width * 4) ||
      png.out_of_memory) {
    throw std::runtime_error(path + ": cannot write PNG (encoding failed)");
  }
  write_file_whole(path, png.bytes);
}

std::vector<uint32_t> read_png_rgba(const std::string& path, int& w, int& h) {
  int channels = 0;
  std::unique_ptr<stbi_uc, void (*)(void*)> data(stbi_load(path.c_str(), &w, &h, &channels, 4), stbi_image_free);
  if (!data) {
    const char* reason = stbi_failure_reason();
    throw std::runtime_error(path + ": " + (reason ? reason : "cannot read image"));
  }
  const std::size_t count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::vector<uint32_t> pixels(count);
  const stbi_uc* p = data.get();
  for (std::size_t i = 0; i < count; ++i, p += 4) pixels[i] = pack_rgba(p[0], p[1], p[2], p[3]);
  return pixels;
}

}  // namespace tr
