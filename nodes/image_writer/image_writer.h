#pragma once
// image_writer: saves every ImageMsg of a stream to a file named by a pattern.
//
//   inputs:   image : ImageMsg      [blocking(8)]
//   parameters:
//     pattern : string = "out/{name}_{seq:06}.png"  fields {name} {seq} {seq:0N} {stamp}
//       {stamp_ns}; .png: 8-bit (linear radiance sRGB-encoded), .exr: linear float
//     only_name : string = ""  only images of this name

#include <memory>

#include "lib/graph/node.h"
#include "msgs/image_msg.h"

namespace relume::nodes {

struct ImageWriterParams {
  std::string pattern = "out/{name}_{seq:06}.png";
  std::string only_name;  // "" = every image
};

class ImageWriter : public graph::Node {
 public:
  explicit ImageWriter(const graph::NodeConfig& config);
  void OnEndOfStream() override;

 private:
  void OnImage(const std::shared_ptr<const msgs::ImageMsg>& image);
  ImageWriterParams params_;
  uint64_t written_ = 0;
};

}  // namespace relume::nodes
