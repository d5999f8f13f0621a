// The URDF loader on arbitrary text (meshes are looked up beside a folder that holds none).
#include "fuzz_support.h"
#include "model/urdf_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return tg::fuzz::expect_clear_errors([&] {
    tg::model::UrdfOptions o;
    o.load_visual_meshes = false;
    const tg::model::RobotModel r = tg::model::load_urdf_string(tg::fuzz::text_of(data, size), "fuzz.urdf", "/nonexistent", o);
    (void)r;
  });
}
