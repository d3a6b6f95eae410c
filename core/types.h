// Typed ids shared by every module (COLMAP's camera_id_t and friends) and the sentinel for
// "none". Ids are plain integers so they serialise as they are; the names say what they count.
#pragma once

#include <cstdint>
#include <limits>

namespace footscan {

using camera_id_t = uint32_t;    // a camera of a rig (unique within the rig file)
using frame_id_t = uint64_t;     // a camera's frame sequence number within a session
using frameset_id_t = uint64_t;  // a synchronized set of frames (one per camera)
using pulse_id_t = uint64_t;     // a trigger pulse, counted by the trigger source
using vertex_id_t = uint32_t;    // a mesh or model vertex
using joint_id_t = uint32_t;     // a model joint

template <typename T>
inline constexpr T kInvalidId = std::numeric_limits<T>::max();

}  // namespace footscan
