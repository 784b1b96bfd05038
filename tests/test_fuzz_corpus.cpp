// Replays every committed fuzz input (fuzz/corpus/<target>/*) through the same target bodies the
// libFuzzer binaries run (fuzz/targets.cpp), so CI checks the seeds and every crash ever found
// without a fuzzer. A failing input aborts with its reason on stderr (or a sanitizer report).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "../fuzz/targets.h"

namespace tr {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> corpus_files(const std::string& target) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(fs::path(TILERAST_FUZZ_CORPUS) / target))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

void replay(const std::string& target, void (*body)(const uint8_t*, std::size_t)) {
  const auto files = corpus_files(target);
  ASSERT_FALSE(files.empty()) << "no corpus for " << target;
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    std::ifstream in(f, std::ios::binary);
    const std::vector<char> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    std::fprintf(stderr, "replay %s\n", f.filename().c_str());
    body(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  }
}

TEST(FuzzCorpus, ObjLoader) { replay("obj_loader", fuzz::obj_loader); }
TEST(FuzzCorpus, Frame) { replay("frame", fuzz::frame); }
TEST(FuzzCorpus, Presenter) { replay("presenter", fuzz::presenter); }

}  // namespace
}  // namespace tr
