// The BVH parser on arbitrary text, then a pose at a few times of any clip it accepts.
#include <vector>

#include "fuzz_support.h"
#include "model/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return tg::fuzz::expect_clear_errors([&] {
    const tg::model::BvhClip clip = tg::model::parse_bvh(tg::fuzz::text_of(data, size), "fuzz.bvh");
    std::vector<tg::Vec3> p(clip.joints.size());
    std::vector<tg::Pose> scratch(clip.joints.size());
    for (double t : {0.0, 0.5 * clip.duration(), clip.duration(), -1.0, 1e9}) tg::model::bvh_positions(clip, t, p, scratch);
  });
}
