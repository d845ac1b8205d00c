// The printed pattern of a tag36h11 tag from libapriltag's own bit codes
// (apriltag_to_image), as the simulator draws it and the photometric tag
// refinement models it.
#pragma once

#include "core/tag_pattern.hpp"

namespace fmc {

// The pattern of tag36h11 id `id`; throws Error when the id is beyond the family.
TagPattern tag36h11_pattern(int id);

}  // namespace fmc
