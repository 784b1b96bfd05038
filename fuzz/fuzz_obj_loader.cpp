#include "targets.h"
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  tr::fuzz::obj_loader(data, size);
  return 0;
}
