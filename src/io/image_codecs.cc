#include "io/image_codecs.h"

#include <dlfcn.h>

#include <mutex>

#include "orthocal/core/error.h"

namespace orthocal::io {

const ImageCodecs& Codecs() {
  static const ImageCodecs* codecs = nullptr;
  static std::string failure;
  static std::once_flag once;
  std::call_once(once, [] {
    std::string tried;
    for (const char* path : {ORTHOCAL_IMAGE_CODECS_BUILD, ORTHOCAL_IMAGE_CODECS_INSTALL}) {
      void* plugin = dlopen(path, RTLD_NOW | RTLD_LOCAL);
      if (!plugin) {
        const char* why = dlerror();
        tried += std::string(tried.empty() ? "" : "; ") + (why ? why : path);
        continue;
      }
      using Entry = const ImageCodecs* (*)();
      const auto entry = reinterpret_cast<Entry>(dlsym(plugin, kImageCodecsEntry));
      if (entry) {
        codecs = entry();
        return;
      }
      tried += std::string(tried.empty() ? "" : "; ") + path + ": no " + kImageCodecsEntry;
    }
    failure = "orthocal cannot load its image codecs (" + tried +
              "); rebuild it (./tools/test) or reinstall it";
  });
  if (!codecs) throw Error(failure);
  return *codecs;
}

}  // namespace orthocal::io
