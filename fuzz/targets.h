#pragma once
// The bodies of the fuzz targets, shared by the libFuzzer mains (fuzz_*.cpp) and the GoogleTest
// replay of the committed corpus (tests/test_fuzz_corpus.cpp), so that CI checks every corpus
// file without a fuzzer. Each function accepts any bytes; a bug shows as a sanitizer report, a
// crash, or an abort with a message on stderr (a backend that differs from the scalar reference,
// a presenter stream that does not draw the frame).
#include <cstddef>
#include <cstdint>

namespace tr::fuzz {

// OBJ + MTL + texture bytes: "<obj>\n#---mtl\n<mtl>\n#---tex\n<image bytes>" (each part optional),
// written to a private directory as a.obj, a.mtl and t.png and loaded with load_obj.
void obj_loader(const uint8_t* data, std::size_t size);

// A triangle soup, transforms, camera, lights, settings and frame size (1x1 .. 512x512) decoded
// from the bytes; rendered twice into one framebuffer (two cameras) by every supported backend at
// several thread counts and tile sizes, each compared byte for byte with a fresh scalar render.
void frame(const uint8_t* data, std::size_t size);

// A sequence of frames of any size, colour mode, glyph, HUD text and invalidations; each encoded
// stream is fed to the strict terminal model of the tests, whose screen must then show the frame.
void presenter(const uint8_t* data, std::size_t size);

}  // namespace tr::fuzz
