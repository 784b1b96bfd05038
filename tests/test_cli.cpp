// The `tilerast` program: exit codes, one-line error messages, and the render command's outputs.
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out;  // stdout and stderr together
};

// Runs a shell command, capturing its output (stdout and stderr together).
Result shell(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Runs the built binary with `args` (a shell fragment); `env` (such as "env NAME=value") goes
// before it.
Result run(const std::string& args, const std::string& env = "") {
  return shell(env + " '" + TILERAST_BINARY + "' " + args);
}

// A per-test scratch directory.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() / ("tilerast_cli_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::string write(const std::string& name, const std::string& content) const {
    std::ofstream(file(name), std::ios::binary) << content;
    return file(name);
  }

 private:
  fs::path path_;
};

// Exactly one line of output, `tilerast: error: ...`, containing `what`, and a non-zero exit.
void expect_error(const Result& r, const std::string& what) {
  EXPECT_NE(r.code, 0) << r.out;
  EXPECT_EQ(r.out.rfind("tilerast: error: ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find(what), std::string::npos) << "expected '" << what << "' in: " << r.out;
  ASSERT_FALSE(r.out.empty());
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "more than one line: " << r.out;
}

// Width and height from a PNG's IHDR chunk; false when the file is not a PNG.
bool png_size(const std::string& path, uint32_t& w, uint32_t& h) {
  std::ifstream f(path, std::ios::binary);
  unsigned char b[24];
  if (!f.read(reinterpret_cast<char*>(b), 24)) return false;
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  for (int i = 0; i < 8; ++i)
    if (b[i] != sig[i]) return false;
  if (std::string(reinterpret_cast<char*>(b + 12), 4) != "IHDR") return false;
  w = (uint32_t(b[16]) << 24) | (uint32_t(b[17]) << 16) | (uint32_t(b[18]) << 8) | b[19];
  h = (uint32_t(b[20]) << 24) | (uint32_t(b[21]) << 16) | (uint32_t(b[22]) << 8) | b[23];
  return true;
}

TEST(Cli, VersionIsPrinted) {
  const Result r = run("--version");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.rfind("tilerast ", 0), 0u) << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;
  EXPECT_NE(run("info").out.find("version:   " + r.out), std::string::npos);
}

TEST(Cli, RenderNeedsExactlyOneOfSceneOrModel) {
  expect_error(run("render"), "--scene or --model");
  expect_error(run("render --scene spot-console --model x.obj"), "--scene or --model");
}

TEST(Cli, UnknownSceneListsTheKnownOnes) {
  const Result r = run("render --scene no-such-scene --out /dev/null");
  expect_error(r, "unknown scene 'no-such-scene'");
  EXPECT_NE(r.out.find("spot-console"), std::string::npos) << r.out;
  // Usage errors all exit 2, whether the parse or the command finds them (these had exited 1).
  EXPECT_EQ(r.code, 2);
  const Result view = run("render --scene spot-console --view bogus --out /dev/null");
  expect_error(view, "--view: bogus not in {color,depth,overdraw}");
  EXPECT_EQ(view.code, 2);
  EXPECT_EQ(run("render --out /dev/null").code, 2);
}

TEST(Cli, MissingAndMalformedModels) {
  TempDir dir;
  const std::string missing = dir.file("missing.obj");
  expect_error(run("render --model '" + missing + "' --out '" + dir.file("a.png") + "'"), missing);
  const std::string bad = dir.write("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n");
  expect_error(run("render --model '" + bad + "' --out '" + dir.file("b.png") + "'"), bad);
  const std::string nan = dir.write("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n");
  expect_error(run("render --model '" + nan + "' --out '" + dir.file("c.png") + "'"), nan);
  EXPECT_FALSE(fs::exists(dir.file("a.png")));
  EXPECT_FALSE(fs::exists(dir.file("b.png")));
}

// A PNG that cannot be written whole is an error, not "wrote": stb_image_write alone reported
// success onto a full device.
TEST(Cli, UnwritableOutput) {
  TempDir dir;
  if (fs::exists("/dev/full")) {
    expect_error(run("render --scene spot-console --out /dev/full"), "/dev/full: cannot write PNG: No space left on device");
  }
  const std::string missing_dir = dir.file("no-such-dir") + "/x.png";
  expect_error(run("render --scene spot-console --out '" + missing_dir + "'"), missing_dir + ": cannot write PNG: No such file");
  expect_error(run("render --scene spot-console --out '" + dir.file("") + "'"), ": cannot write PNG: Is a directory");
}

TEST(Cli, BadSizes) {
  TempDir dir;
  const std::string out = " --out '" + dir.file("x.png") + "'";
  expect_error(run("render --scene spot-console --size 0x0" + out), "--size");
  expect_error(run("render --scene spot-console --size 99999x10" + out), "--size");
  const Result abc = run("render --scene spot-console --size abc" + out);
  expect_error(abc, "expected WxH");
  EXPECT_EQ(abc.code, 2) << "a usage error, as those the parse finds";
  expect_error(run("render --scene spot-console --size 10x10x" + out), "--size");
  // Sides past int were wrapped round (4294967360 was 64); signs and spaces are not sizes.
  expect_error(run("render --scene spot-console --size 4294967360x10" + out), "4294967360x10 is outside 1x1 .. 8192x8192");
  expect_error(run("render --scene spot-console --size 99999999999999999999x10" + out), "is outside");
  expect_error(run("render --scene spot-console --size -64x48" + out), "expected WxH");
  expect_error(run("render --scene spot-console --size '+64x48'" + out), "expected WxH");
  expect_error(run("render --scene spot-console --size ' 64x48'" + out), "expected WxH");
  expect_error(run("render --scene spot-console --size ''" + out), "--size: must not be empty");
  expect_error(run("render --scene spot-console --out ''"), "--out: must not be empty");
  EXPECT_FALSE(fs::exists(dir.file("x.png")));
  ASSERT_EQ(run("render --scene spot-console --size 0064x048" + out).code, 0);
  uint32_t w = 0, h = 0;
  ASSERT_TRUE(png_size(dir.file("x.png"), w, h));
  EXPECT_EQ(w, 64u);
  EXPECT_EQ(h, 48u);
}

// Output that does not reach standard output (a full disk, a closed descriptor) is an error: check
// exits 2 (as cmp does), the others 1. All had exited 0.
TEST(Cli, UnwrittenStandardOutputIsAnError) {
  const std::string bin = std::string("'") + TILERAST_BINARY + "'";
  const std::string check = bin + " check --scene spot-console --frame 0 --threads 1 --tile-size 16";
  for (const std::string& to : {std::string(">&-"), std::string("> /dev/full")}) {
    if (to == "> /dev/full" && !fs::exists("/dev/full")) continue;
    const Result c = shell("(" + check + " " + to + ") 2>&1");
    EXPECT_EQ(c.code, 2) << to << ": " << c.out;
    EXPECT_NE(c.out.find("tilerast: error: writing to standard output: "), std::string::npos) << c.out;
    const Result i = shell("(" + bin + " info " + to + ") 2>&1");
    EXPECT_EQ(i.code, 1) << to << ": " << i.out;
    // A help text that was not written is no help (CLI11 alone exited 0).
    for (const std::string help : {" --help ", " render --help "}) {
      const Result h = shell("(" + bin + help + to + ") 2>&1");
      EXPECT_EQ(h.code, 1) << help << to << ": " << h.out;
      EXPECT_NE(h.out.find("tilerast: error: writing to standard output: "), std::string::npos) << h.out;
    }
  }
}

// The default PNG's name says the view (a depth render had replaced the colour one of the same
// frame), and a PNG is never written over the model it was rendered from.
TEST(Cli, DefaultNamesAndTheModelAreNotOverwritten) {
  TempDir dir;
  const std::string bin = std::string("'") + TILERAST_BINARY + "'";
  const std::string in_dir = "cd '" + fs::path(dir.file("x")).parent_path().string() + "' && " + bin;
  ASSERT_EQ(shell(in_dir + " render --scene spot-console --frame 3 >/dev/null").code, 0);
  ASSERT_EQ(shell(in_dir + " render --scene spot-console --frame 3 --view depth >/dev/null").code, 0);
  uint32_t w = 0, h = 0;
  EXPECT_TRUE(png_size(dir.file("spot-console-frame3.png"), w, h));
  EXPECT_TRUE(png_size(dir.file("spot-console-frame3-depth.png"), w, h));
  // A model's PNG is named after its file (all had been model-frameK.png, each replacing the last).
  ASSERT_EQ(shell(in_dir + " render --model teapot.obj --size 32x32 --frame 2 >/dev/null").code, 0);
  ASSERT_EQ(shell(in_dir + " render --model cow.obj --size 32x32 --frame 2 --view overdraw >/dev/null").code, 0);
  EXPECT_TRUE(png_size(dir.file("teapot-frame2.png"), w, h));
  EXPECT_TRUE(png_size(dir.file("cow-frame2-overdraw.png"), w, h));
  std::ifstream model_in(std::string(TILERAST_ASSET_DIR) + "/teapot.obj", std::ios::binary);
  const std::string obj((std::istreambuf_iterator<char>(model_in)), std::istreambuf_iterator<char>());
  const std::string model = dir.write("self.obj", obj), link = dir.file("link.png");
  fs::create_symlink(model, link);
  for (const std::string& out : {model, link}) {
    expect_error(run("render --model '" + model + "' --size 32x32 --out '" + out + "'"), "is the model");
  }
  std::ifstream after(model, std::ios::binary);
  EXPECT_TRUE(std::string((std::istreambuf_iterator<char>(after)), std::istreambuf_iterator<char>()) == obj);
  // Nor over one of its textures (--out spot_texture.png had replaced spot's).
  fs::create_directories(dir.file("spot"));
  for (const char* f : {"spot.obj", "spot.mtl", "spot_texture.png"})
    fs::copy_file(std::string(TILERAST_ASSET_DIR) + "/spot/" + f, dir.file(std::string("spot/") + f));
  const std::string texture = dir.file("spot/spot_texture.png");
  const auto texture_size = fs::file_size(texture);
  expect_error(run("render --model '" + dir.file("spot/spot.obj") + "' --size 32x32 --out '" + texture + "'"),
               "is the texture " + texture + " of the model; not overwritten");
  EXPECT_EQ(fs::file_size(texture), texture_size);
}

// --distance moves the camera: nearer than the model's bounding sphere the near plane cuts it, and
// check compares those clipped frames too (quads-64's camera, at the origin, stays).
TEST(Cli, DistanceMovesTheCamera) {
  TempDir dir;
  const std::string near = dir.file("near.png"), standard = dir.file("standard.png"), same = dir.file("same.png");
  ASSERT_EQ(run("render --scene spot-console --distance 0.8 -v --out '" + near + "'").code, 0);
  ASSERT_EQ(run("render --scene spot-console --out '" + standard + "'").code, 0);
  ASSERT_EQ(run("render --scene spot-console --distance 2.5 --out '" + same + "'").code, 0);
  auto bytes = [](const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  EXPECT_NE(bytes(near), bytes(standard));
  EXPECT_EQ(bytes(same), bytes(standard));
  const Result clipped = run("render --scene spot-console --distance 0.8 --frames 1 -v");
  EXPECT_EQ(clipped.out.find(" 0 clipped"), std::string::npos) << "nothing was clipped: " << clipped.out;
  const Result check = run("check --scene spot-console,quads-64 --distance 0.5,0.8 --frame 0 --threads 1,2 --tile-size 16");
  EXPECT_EQ(check.code, 0) << check.out;
  EXPECT_NE(check.out.find("spot-console 240x134 frame 0 phong perspective distance 0.5: identical in all"), std::string::npos) << check.out;
  EXPECT_NE(check.out.find("identical: 3 frames"), std::string::npos) << check.out;  // quads-64 once
  const Result fixed = run("render --scene quads-64 --size 64x64 --distance 1 --out '" + dir.file("q.png") + "'");
  EXPECT_EQ(fixed.code, 0);
  EXPECT_NE(fixed.out.find("tilerast: warning: quads-64's camera is fixed"), std::string::npos) << fixed.out;
  expect_error(run("render --scene spot-console --distance 0"), "--distance: 0 is outside 0.01 to 1000");
  expect_error(run("render --scene spot-console --distance 1e3"), "--distance: '1e3' is not a decimal number");
  expect_error(run("check --scene spot-console --distance 1,nan"), "--distance: 'nan' is not a decimal number");
  expect_error(run("demo --distance 0.1 --frames 1"), "--distance: 0.1 is outside 0.6 to 20");
}

// --hold is for a run of --frames N (without it only q or a signal ends the run, and the hold with it).
TEST(Cli, HoldNeedsFrames) {
  const Result r = run("demo --hold --color truecolor");
  expect_error(r, "--hold requires --frames");
  EXPECT_EQ(r.code, 2);
}

// Threads the system will not start (here: stacks that do not fit in the address space left by
// ulimit -v) are one error line, before any frame. oneTBB starts its workers from its own workers
// too, and one failing there had ended the process in std::terminate ("terminate called after
// throwing an instance of 'std::runtime_error'", status 134). Out of memory is said as such, not
// as "std::bad_alloc". (Not under the sanitizers, whose shadow memory needs no address-space limit.)
TEST(Cli, WhatTheSystemWillNotGiveIsOneErrorLine) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "ulimit -v and the sanitizers' shadow memory do not mix";
#else
  TempDir dir;
  const std::string out = dir.file("x.png");
  // 150000: not even the threads' stacks fit. 400000: their stacks fit, but not as well the heap
  // arenas their first allocations reserve (the refusal's trial had not allocated, and the first
  // frame's workers then failed to start, ending the process in std::terminate in 3 of 3 runs).
  for (const char* limit : {"150000", "400000"}) {
    const Result threads = shell(std::string("(ulimit -v ") + limit + " && '" + TILERAST_BINARY +
                                 "' render --scene spot-console --threads 64 --out '" + out + "')");
    expect_error(threads, "cannot start 64 threads: only ");
    EXPECT_EQ(threads.code, 1) << "ulimit -v " << limit;
  }
  const Result memory = shell("(ulimit -v 300000 && '" + std::string(TILERAST_BINARY) +
                              "' render --scene spot-console --size 8000x8000 --threads 1 --out '" + out + "')");
  expect_error(memory, "out of memory");
  EXPECT_EQ(memory.code, 1);
#endif
}

// A number option names what is wrong with its value (CLI11's range check had said "Value abc not in
// range 0 to 256" of what is no number at all).
TEST(Cli, BadNumbers) {
  expect_error(run("render --scene spot-console --threads abc"), "--threads: 'abc' is not a whole number (0 to 256)");
  expect_error(run("render --scene spot-console --threads 1.5"), "'1.5' is not a whole number");
  expect_error(run("render --scene spot-console --threads 99999999999999999999"), "99999999999999999999 is outside 0 to 256");
  expect_error(run("render --scene spot-console --frame -1"), "--frame: -1 is outside 0 to 1000000");
  expect_error(run("render --scene spot-console --tile-size 17"), "--tile-size: '17' is not 0, 16, 32, 64 or 128");
  expect_error(run("check --scene spot-console --threads 1,x"), "--threads: 'x' is not a whole number (1 to 256)");
  expect_error(run("demo --fps 1e3 --frames 1"), "--fps: '1e3' is not a whole number (0 to 1000)");
  // Decimal only: CLI11 alone read "010" as octal 8 and "0x10" as 16.
  expect_error(run("render --scene spot-console --frame 0x10"), "'0x10' is not a whole number");
  TempDir dir;
  const std::string ten = dir.file("ten.png"), padded = dir.file("padded.png");
  ASSERT_EQ(run("render --scene spot-console --frame 10 --out '" + ten + "'").code, 0);
  ASSERT_EQ(run("render --scene spot-console --frame 010 --out '" + padded + "'").code, 0);
  std::ifstream a(ten, std::ios::binary), b(padded, std::ios::binary);
  EXPECT_TRUE(std::string(std::istreambuf_iterator<char>(a), {}) == std::string(std::istreambuf_iterator<char>(b), {}));
  // A tile side is a decimal number too ("016" had been refused where "--threads 010" was ten).
  const Result tile = run("render --scene spot-console --tile-size 016 -v --out '" + padded + "'");
  EXPECT_EQ(tile.code, 0) << tile.out;
  EXPECT_NE(tile.out.find(", tile 16)"), std::string::npos) << tile.out;
  EXPECT_EQ(run("check --scene spot-console --frame 0 --threads 1 --tile-size 016,0032").code, 0);
  expect_error(run("render --scene spot-console --tile-size 0x10"), "--tile-size: '0x10' is not 0, 16, 32, 64 or 128");
}

// --out - (or a path that is stdout's own file) puts the PNG on standard output, and whatever is
// printed goes to stderr: the "wrote" line had overwritten the PNG's signature.
TEST(Cli, PngOnStandardOutput) {
  TempDir dir;
  const std::string bin = std::string("'") + TILERAST_BINARY + "'";
  const std::string ref = dir.file("ref.png");
  ASSERT_EQ(run("render --scene spot-console --view overdraw --out '" + ref + "'").code, 0);
  std::ifstream rf(ref, std::ios::binary);
  const std::string want((std::istreambuf_iterator<char>(rf)), std::istreambuf_iterator<char>());
  for (const std::string out : {"-", "/dev/stdout"}) {
    const std::string png = dir.file("out.png"), messages = dir.file("messages.txt");
    const Result r = shell("(" + bin + " render --scene spot-console -v --view overdraw --out " + out + " > '" + png +
                           "' 2> '" + messages + "')");
    ASSERT_EQ(r.code, 0) << out << ": " << r.out;
    std::ifstream pf(png, std::ios::binary);
    EXPECT_TRUE(std::string((std::istreambuf_iterator<char>(pf)), std::istreambuf_iterator<char>()) == want) << out;
    std::ifstream m(messages);
    const std::string text((std::istreambuf_iterator<char>(m)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("triangles: "), std::string::npos) << text;
    EXPECT_NE(text.find("overdraw: "), std::string::npos) << text;
    EXPECT_NE(text.find("wrote "), std::string::npos) << text;
  }
  // /dev/stdout is written through stdout, not opened again (which truncated what came before).
  const std::string mixed = dir.file("mixed.bin");
  ASSERT_EQ(shell("(echo BEFORE; " + bin + " render --scene spot-console --view overdraw --out /dev/stdout 2>/dev/null; echo AFTER) > '" + mixed + "'").code, 0);
  std::ifstream mf(mixed, std::ios::binary);
  EXPECT_TRUE(std::string((std::istreambuf_iterator<char>(mf)), std::istreambuf_iterator<char>()) == "BEFORE\n" + want + "AFTER\n");
}

// A PNG that cannot be written whole leaves the file that was there as it was (it is written
// beside it and renamed over it), and no file of its own.
TEST(Cli, FailedWriteKeepsTheFileThatWasThere) {
  TempDir dir;
  const std::string png = dir.write("keep.png", "what was there");
  const std::string bin = std::string("'") + TILERAST_BINARY + "'";
  // (No trap for SIGXFSZ: the program ignores it, so that the write fails with EFBIG and cleans up.)
  const Result r = shell("(ulimit -f 4; " + bin + " render --scene spot-console --size 1000x1000 --out '" + png + "')");
  expect_error(r, png + ": cannot write PNG: File too large");
  std::ifstream f(png);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "what was there");
  int files = 0;
  for (const auto& e : fs::directory_iterator(fs::path(png).parent_path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  // Through a symbolic link, the file it names is kept, and so is the link (it had been removed,
  // its file left truncated); a name too long for a suffix is kept too (it had been written in
  // place, then removed).
  const std::string link = dir.file("link.png"), long_name = dir.write(std::string(240, 'a') + ".png", "long");
  fs::create_symlink(png, link);
  for (const std::string& out : {link, long_name}) {
    expect_error(shell("(trap '' XFSZ; ulimit -f 4; " + bin + " render --scene spot-console --size 1000x1000 --out '" + out + "')"),
                 "cannot write PNG: File too large");
  }
  EXPECT_TRUE(fs::is_symlink(link));
  std::ifstream kept(png), kept_long(long_name);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(kept)), std::istreambuf_iterator<char>()), "what was there");
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(kept_long)), std::istreambuf_iterator<char>()), "long");
  fs::remove(link);
  fs::remove(long_name);
  // Written whole, it replaces the file, keeping its permissions.
  fs::permissions(png, fs::perms::owner_read | fs::perms::owner_write);
  ASSERT_EQ(run("render --scene spot-console --out '" + png + "'").code, 0);
  uint32_t w = 0, h = 0;
  ASSERT_TRUE(png_size(png, w, h));
  EXPECT_EQ(fs::status(png).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  // ... but not a set-user-ID or set-group-ID bit.
  fs::permissions(png, fs::perms::owner_all | fs::perms::set_uid | fs::perms::set_gid);
  ASSERT_EQ(run("render --scene spot-console --out '" + png + "'").code, 0);
  EXPECT_EQ(fs::status(png).permissions() & (fs::perms::mask), fs::perms::owner_all);
  // A file with another hard link is written in place: both names show the new picture.
  const std::string other = dir.file("other.png");
  fs::create_hard_link(png, other);
  ASSERT_EQ(run("render --scene spot-console --size 64x48 --out '" + png + "'").code, 0);
  ASSERT_TRUE(png_size(other, w, h));
  EXPECT_EQ(w, 64u);
  EXPECT_EQ(fs::hard_link_count(png), 2u);
}

TEST(Cli, UnknownOptionAndBackend) {
  expect_error(run("render --scene spot-console --no-such-option"), "no-such-option");
  expect_error(run("render --scene spot-console --backend bogus"), "bogus");
  // (CLI11 alone reports an unknown first word as a missing subcommand, without the word.)
  expect_error(run("no-such-command"), "unknown command 'no-such-command' (render, demo, check or info");
  expect_error(run(""), "subcommand");
  // Arguments a command does not take, in the order given (CLI11 alone reverses them).
  expect_error(run("info --shading flat"), "not expected: --shading flat");
  TempDir dir;
  const Result r = run("render --scene spot-console --backend scalar --out '" + dir.file("s.png") + "'");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("scalar"), std::string::npos) << r.out;
}

TEST(Cli, RenderSpotConsoleWritesA240x134Png) {
  TempDir dir;
  const std::string png = dir.file("x.png");
  const Result r = run("render --scene spot-console --out '" + png + "'");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote " + png + " (240x134"), std::string::npos) << r.out;
  uint32_t w = 0, h = 0;
  ASSERT_TRUE(png_size(png, w, h));
  EXPECT_EQ(w, 240u);
  EXPECT_EQ(h, 134u);
  // --size overrides the scene's size.
  const std::string small = dir.file("small.png");
  ASSERT_EQ(run("render --scene spot-console --size 64x48 --out '" + small + "'").code, 0);
  ASSERT_TRUE(png_size(small, w, h));
  EXPECT_EQ(w, 64u);
  EXPECT_EQ(h, 48u);
}

TEST(Cli, DepthAndOverdrawViews) {
  TempDir dir;
  uint32_t w = 0, h = 0;
  const std::string depth = dir.file("depth.png");
  const Result d = run("render --scene spot-console --view depth --out '" + depth + "'");
  ASSERT_EQ(d.code, 0) << d.out;
  ASSERT_TRUE(png_size(depth, w, h));
  EXPECT_EQ(w, 240u);
  const std::string over = dir.file("over.png");
  const Result o = run("render --scene spot-console --view overdraw --out '" + over + "'");
  ASSERT_EQ(o.code, 0) << o.out;
  ASSERT_TRUE(png_size(over, w, h));
  EXPECT_EQ(o.out.rfind("overdraw: ", 0), 0u) << o.out;
  EXPECT_NE(o.out.find("per covered pixel"), std::string::npos) << o.out;
  expect_error(run("render --scene spot-console --view nope --out '" + dir.file("n.png") + "'"), "--view");
  // More than 5 fragments a pixel spread over the colours (quads-64 had been one red square).
  const Result quads = run("render --scene quads-64 --size 96x54 --view overdraw --out '" + over + "'");
  EXPECT_EQ(quads.code, 0) << quads.out;
  EXPECT_NE(quads.out.find("max 64; >=5: 5184; colours on a log scale, 1 blue to 64 red\n"), std::string::npos) << quads.out;
  // Wireframe lines write no depth: the view would be black without a word.
  const Result wire = run("render --scene spot-console --view depth --primitives wireframe --out '" + depth + "'");
  EXPECT_EQ(wire.code, 0) << wire.out;
  EXPECT_NE(wire.out.find("tilerast: warning: --view depth shows what triangles wrote; wireframe lines write no depth"),
            std::string::npos) << wire.out;
}

TEST(Cli, FramesPrintsOneTimingLine) {
  const Result r = run("render --scene spot-console --frames 3");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;
  for (const char* word : {"3 frames", "median", "min", "max", "ms"}) EXPECT_NE(r.out.find(word), std::string::npos) << word << ": " << r.out;
  // -v adds the last frame's statistics and each stage's median over the frames.
  const Result v = run("render --scene spot-console --frames 3 -v");
  ASSERT_EQ(v.code, 0) << v.out;
  for (const char* line : {"\nstages (ms, ", "\nstages (median ms): prepare "}) EXPECT_NE(v.out.find(line), std::string::npos) << line << v.out;
  for (const char* word : {", vertex ", ", primitive ", ", raster ", ", lines "}) EXPECT_NE(v.out.find(word), std::string::npos) << word << v.out;
  // ... and how the frame ran: a frame too small to share on the calling thread alone.
  EXPECT_NE(run("render --scene spot-console --frames 1 -v --threads 2").out.find("\nstages (ms, banded, 2 threads): "),
            std::string::npos);
  EXPECT_NE(run("render --scene spot-console --frames 1 -v --threads 2 --size 64x64").out.find("\nstages (ms, 1 thread): "),
            std::string::npos);
  EXPECT_NE(run("render --scene sphere-1m --frames 1 -v --threads 2 --size 64x64").out.find("\nstages (ms, 2 threads): "),
            std::string::npos);
  // The PNG of --frames N is frame N - 1's: a --frame beside it would be ignored.
  expect_error(run("render --scene spot-console --frames 3 --frame 5"), "--frame excludes --frames");
}

// --model paths are relative to the working directory (README: `render --model assets/teapot.obj`
// from the checkout had looked for assets/assets/teapot.obj); a name that is no file there is
// looked for in the assets directory, and a missing file's error names it under the directory.
TEST(Cli, ModelPathsAreRelativeToTheWorkingDirectory) {
  TempDir dir;
  dir.write("here.obj", "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n");
  const std::string in_dir = "cd '" + dir.file("") + "' &&";
  const Result here = run("render --model here.obj --size 32x32 --out out.png", in_dir);
  EXPECT_EQ(here.code, 0) << here.out;
  EXPECT_TRUE(fs::exists(dir.file("out.png")));
  const Result asset = run("render --model teapot.obj --size 32x32 --out teapot.png", in_dir);
  EXPECT_EQ(asset.code, 0) << asset.out;
  const Result missing = run("render --model sub/../nothing.obj --size 32x32 --out x.png", in_dir);
  expect_error(missing, fs::path(dir.file("nothing.obj")).lexically_normal().string() + ": file not found");
  // ... and the assets directory it was not in either.
  const Result nowhere = run("render --model nothing.obj --size 32x32 --out x.png", in_dir + " TILERAST_ASSETS=/no/assets");
  expect_error(nowhere, "nothing.obj: file not found (nor in the assets directory, /no/assets)");
}

// The demo's default models are the assets directory's own: a cow.obj in the working directory had
// been shown (here, a broken one would have been an error), and a missing asset's error had named
// the working directory.
TEST(Cli, DemoDefaultModelsComeFromTheAssets) {
  TempDir dir;
  dir.write("cow.obj", "v 0 0 0\nf 1 2 3\n");
  // (In a subshell, so that its stderr is captured while the frames go to /dev/null.)
  auto demo = [&](const std::string& env) {
    return shell("(" + env + " env -u NO_COLOR LC_ALL=C.UTF-8 TERM=xterm-256color '" + TILERAST_BINARY + "' demo --frames 1 --size 16x16 > /dev/null)");
  };
  const Result ok = demo("cd '" + dir.file("") + "' &&");
  EXPECT_EQ(ok.code, 0) << ok.out;
  const std::string none = dir.file("no-assets");
  expect_error(demo("TILERAST_ASSETS='" + none + "'"), none + "/spot/spot.obj: file not found");
}

// A model whose material names a missing texture renders with its Kd colour and a warning line.
TEST(Cli, MissingTextureIsAWarningInBothRenderModes) {
  TempDir dir;
  dir.write("m.mtl", "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd no_such_texture.png\n");
  const std::string obj = dir.write("m.obj", "mtllib m.mtl\nusemtl m\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n");
  const Result one = run("render --model '" + obj + "' --size 32x32 --out '" + dir.file("one.png") + "'");
  EXPECT_EQ(one.code, 0) << one.out;
  EXPECT_NE(one.out.find("tilerast: warning: "), std::string::npos) << one.out;
  EXPECT_NE(one.out.find("no_such_texture.png"), std::string::npos) << one.out;
  // With --frames too (the warnings are read after the frames: the model loads on the first one).
  const Result timed = run("render --model '" + obj + "' --size 32x32 --frames 1");
  EXPECT_EQ(timed.code, 0) << timed.out;
  EXPECT_NE(timed.out.find("tilerast: warning: "), std::string::npos) << timed.out;
}

// `check`: every configuration asked for against the scalar reference; exit 0 when all are
// identical, 1 when one differs (a pixel changed on purpose here), 2 on an error.
TEST(Cli, CheckComparesEveryConfigurationWithTheReference) {
  const Result ok = run("check --scene spot-console --frame 0,17 --threads 1,3 --tile-size 16,64");
  ASSERT_EQ(ok.code, 0) << ok.out;
  EXPECT_NE(ok.out.find("spot-console 240x134 frame 17 phong perspective: identical in all"), std::string::npos) << ok.out;
  EXPECT_NE(ok.out.find("identical: 2 frames x "), std::string::npos) << ok.out;

  TempDir dir;
  const std::string obj = dir.write("t.obj", "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n");
  const Result model = run("check --model '" + obj + "' --size 40x30 --frame 5 --shading all --projection all -v");
  ASSERT_EQ(model.code, 0) << model.out;
  EXPECT_NE(model.out.find("identical: 8 frames x "), std::string::npos) << model.out;  // 4 shadings x 2 projections
  EXPECT_NE(model.out.find(" ms)\n"), std::string::npos) << model.out;              // -v: a line per configuration

  const Result differs = run("check --scene spot-console --frame 3 --threads 2,3 --tile-size 32 --backend scalar",
                             "env TILERAST_TEST_CHECK_CORRUPT=1");
  EXPECT_EQ(differs.code, 1) << differs.out;
  EXPECT_NE(differs.out.find("frame 3 phong perspective: 1 of 2 differ"), std::string::npos) << differs.out;
  EXPECT_NE(differs.out.find("scalar, 2 threads, tile 32: first difference at pixel (120, 67): colour "), std::string::npos)
      << differs.out;
  EXPECT_NE(differs.out.find("; 1 colour and 0 depth values differ"), std::string::npos) << differs.out;
  EXPECT_NE(differs.out.find("DIFFERENT: 1 of 2 renders (1 of 1 frames)"), std::string::npos) << differs.out;

  for (const char* args : {"check --scene no-such-scene", "check --model /no/such/model.obj", "check --size 0x5"}) {
    const Result r = run(args);
    expect_error(r, "");
    EXPECT_EQ(r.code, 2) << args << ": " << r.out;
  }
  EXPECT_EQ(run("check --backend bogus").code, 2);
  EXPECT_EQ(run("check --threads 0").code, 2);
}

// The demo loads every model it is given before it writes anything: a bad one anywhere in the list
// is a one-line error (switching to it with n had ended the demo mid-run), and every model's
// warnings are printed (only the first model's had been).
TEST(Cli, DemoLoadsEveryModelBeforeTakingTheScreen) {
  expect_error(run("demo cow.obj /no/such/model.obj --frames 1 --color truecolor"), "/no/such/model.obj: file not found");
  TempDir dir;
  dir.write("m.mtl", "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd no_such_texture.png\n");
  const std::string obj = dir.write("m.obj", "mtllib m.mtl\nusemtl m\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n");
  const Result r = run("demo cow.obj '" + obj + "' --frames 1 --size 8x8 --color truecolor");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("tilerast: warning: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no_such_texture.png"), std::string::npos) << r.out;
}

// Half blocks need a terminal that takes UTF-8, which the locale names: without one the demo draws
// spaces (one pixel a cell) and says so once; --glyph halfblock draws half blocks anyway.
TEST(Cli, DemoDrawsSpacesWithoutAUtf8Locale) {
  auto demo = [](const std::string& env, const std::string& args) {
    return shell("env -u NO_COLOR -u LC_ALL -u LC_CTYPE -u LANG " + env + " TERM=xterm-256color '" + TILERAST_BINARY +
                 "' demo --frames 1 --size 8x8 --hud off" + args);
  };
  const std::string half_block = "\xe2\x96\x80", warning = "tilerast: warning: the locale is not UTF-8";
  const Result c = demo("LANG=C", "");
  EXPECT_EQ(c.code, 0) << c.out;
  EXPECT_NE(c.out.find(warning + " (LANG=C)"), std::string::npos) << c.out;
  EXPECT_EQ(c.out.find(half_block), std::string::npos);
  const Result unset = demo("", "");
  EXPECT_NE(unset.out.find(warning + " (none of LC_ALL, LC_CTYPE and LANG is set)"), std::string::npos) << unset.out;
  const Result forced = demo("LANG=C", " --glyph halfblock");
  EXPECT_EQ(forced.out.find(warning), std::string::npos) << forced.out;
  EXPECT_NE(forced.out.find(half_block), std::string::npos);
  const Result utf8 = demo("LANG=C LC_CTYPE=en_US.utf8", "");
  EXPECT_EQ(utf8.out.find(warning), std::string::npos) << utf8.out;
  EXPECT_NE(utf8.out.find(half_block), std::string::npos);
  EXPECT_NE(demo("LANG=C.UTF-8 LC_ALL=POSIX", "").out.find(warning + " (LC_ALL=POSIX)"), std::string::npos);
}

// `cmake --install` puts the program in <prefix>/bin and the assets in <prefix>/share/tilerast/assets,
// where the program looks first (a checkout's assets/ otherwise); TILERAST_ASSETS overrides both.
// Each stand-in teapot here has its own triangle count, so -v shows which one was read.
TEST(Cli, AnInstalledProgramFindsItsAssetsBesideIt) {
  TempDir dir;
  fs::create_directories(dir.file("prefix/bin"));
  fs::create_directories(dir.file("prefix/share/tilerast/assets"));
  fs::copy_file(TILERAST_BINARY, dir.file("prefix/bin/tilerast"));
  fs::permissions(dir.file("prefix/bin/tilerast"), fs::perms::owner_all, fs::perm_options::add);
  const std::string one = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
  dir.write("prefix/share/tilerast/assets/teapot.obj", one);
  fs::create_directories(dir.file("other"));
  dir.write("other/teapot.obj", one + "f 1 3 2\n");
  const std::string args = " render --model teapot.obj --size 16x16 --frames 1 --cull none -v";
  const Result installed = shell("cd '" + dir.file("") + "' && ./prefix/bin/tilerast" + args);
  ASSERT_EQ(installed.code, 0) << installed.out;
  EXPECT_NE(installed.out.find("triangles: 1 submitted"), std::string::npos) << installed.out;
  const Result overridden = shell("cd '" + dir.file("") + "' && env TILERAST_ASSETS='" + dir.file("other") + "' ./prefix/bin/tilerast" + args);
  ASSERT_EQ(overridden.code, 0) << overridden.out;
  EXPECT_NE(overridden.out.find("triangles: 2 submitted"), std::string::npos) << overridden.out;
  // The build's own program reads the checkout's teapot (far more than two triangles).
  const Result checkout = run(args.substr(1));
  ASSERT_EQ(checkout.code, 0) << checkout.out;
  EXPECT_EQ(checkout.out.find("triangles: 1 submitted"), std::string::npos) << checkout.out;
  EXPECT_EQ(checkout.out.find("triangles: 2 submitted"), std::string::npos) << checkout.out;
}

TEST(Cli, InfoDescribesTheCpu) {
  const Result r = run("info");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("scalar"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("tile size"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\nassets:    /"), std::string::npos) << r.out;
}

}  // namespace
