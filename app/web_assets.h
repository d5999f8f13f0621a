#pragma once
// The dashboard's page (app/web), compiled into the binary by cmake/embed_web.cmake: the page
// needs no file at run time and no network (no CDN).
#include <cstddef>

namespace tg::app::web {

struct Asset {
  const char* path;  // URL path: "/", "/app.js", ...
  const char* type;  // Content-Type
  const unsigned char* data;
  std::size_t size;
};
extern const Asset kAssets[];
extern const std::size_t kAssetCount;

}  // namespace tg::app::web
