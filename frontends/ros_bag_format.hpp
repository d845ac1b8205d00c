// The ROS1 bag format 2.0 (wiki.ros.org/Bags/Format/2.0) checked record by
// record before rosbag_storage reads a bag: rosbag trusts every length and
// offset in the file (a corrupt length makes it allocate up to 4 GiB, an
// index entry past its chunk makes it read beyond its buffer), so a bag is
// handed to it only when its structure holds together.
#pragma once

#include <string>

namespace fmc {

// Throws InputError naming the bag, the byte offset and the record or field
// that is wrong: not a bag of format 2.0, cut off (where the index should
// start and where the file ends, with `rosbag reindex` as the fix), without
// an index, or corrupt. Reads the record headers and the index; the data of
// compressed chunks is left to rosbag, which checks its decompression. A
// file that passed is not walked again while its size and time are the same.
void check_ros_bag_structure(const std::string& path);

}  // namespace fmc
