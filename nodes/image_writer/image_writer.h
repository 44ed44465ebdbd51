#pragma once
// image_writer: saves every ImageMsg of a stream to a file named by a pattern.
//
//   inputs:   image : ImageMsg      [blocking(8)]
//   params:   pattern ("out/{name}_{seq:06}.png")  fields {name} {seq} {seq:0N} {stamp} {stamp_ns};
//                                   the extension picks PNG (8-bit) or EXR (linear float)
//             only_name ("")        write only images with this name; "" = all

#include <memory>

#include "lib/graph/node.h"
#include "msgs/image_msg.h"

namespace relume::nodes {

class ImageWriter : public graph::Node {
 public:
  explicit ImageWriter(const graph::NodeConfig& config);
  void OnEndOfStream() override;

 private:
  void OnImage(const std::shared_ptr<const msgs::ImageMsg>& image);
  std::string pattern_, only_name_;
  uint64_t written_ = 0;
};

}  // namespace relume::nodes
