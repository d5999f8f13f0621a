#include "twin/object_id.h"

#include "core/error.h"

namespace tg::twin {

namespace {
constexpr int kIndexBits = 20, kSegmentBits = 8;
constexpr std::int32_t kIndexMask = (1 << kIndexBits) - 1, kSegmentMask = (1 << kSegmentBits) - 1;
}  // namespace

const char* object_kind_name(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::Background: return "background";
    case ObjectKind::Link: return "link";
    case ObjectKind::Floor: return "floor";
    case ObjectKind::Prop: return "prop";
    case ObjectKind::Human: return "human";
  }
  return "background";
}

std::int32_t encode_object(const ObjectId& id) {
  if (id.kind == ObjectKind::Background) return 0;
  // index + 1 and segment + 1 keep -1 representable.
  TG_ASSERT(id.index + 1 >= 0 && id.index + 1 <= kIndexMask, "encode_object: index out of range");
  TG_ASSERT(id.segment + 1 >= 0 && id.segment + 1 <= kSegmentMask, "encode_object: segment out of range");
  return (static_cast<std::int32_t>(id.kind) << (kIndexBits + kSegmentBits)) |
         (static_cast<std::int32_t>(id.index + 1) << kSegmentBits) | static_cast<std::int32_t>(id.segment + 1);
}

ObjectId decode_object(std::int32_t code) {
  ObjectId id;
  const int kind = (code >> (kIndexBits + kSegmentBits)) & 0xF;
  if (code <= 0 || kind > static_cast<int>(ObjectKind::Human)) return id;
  id.kind = static_cast<ObjectKind>(kind);
  id.index = ((code >> kSegmentBits) & kIndexMask) - 1;
  id.segment = (code & kSegmentMask) - 1;
  return id;
}

}  // namespace tg::twin
