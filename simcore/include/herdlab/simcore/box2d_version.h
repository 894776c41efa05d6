// The version of the Box2D library linked in (b2_version), e.g. "2.4.1": recorded with
// every experiment, since a different Box2D may simulate differently.
#pragma once

#include <string>

namespace herdlab {

std::string box2dVersion();

}  // namespace herdlab
