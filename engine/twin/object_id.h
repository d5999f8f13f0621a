#pragma once
// What a pixel of the id image shows, as a typed value: a robot link, the floor, a prop or a
// segment of a human. The renderer only carries an int32 per instance; encode_object and
// decode_object are the one place that maps between the two.
#include <cstdint>
#include <string>

namespace tg::twin {

enum class ObjectKind : std::uint8_t { Background = 0, Link = 1, Floor = 2, Prop = 3, Human = 4 };

struct ObjectId {
  ObjectKind kind = ObjectKind::Background;
  int index = -1;    // tree link, prop or human index (-1 for background and floor)
  int segment = -1;  // human capsule segment, -1 otherwise
  bool operator==(const ObjectId&) const = default;
};

const char* object_kind_name(ObjectKind kind);  // "background", "link", "floor", "prop", "human"

// Kind in the top 4 bits, index in the next 20, segment in the low 8; 0 is the background.
std::int32_t encode_object(const ObjectId& id);
ObjectId decode_object(std::int32_t code);

}  // namespace tg::twin
