#include "nodes/image_writer/image_writer.h"

#include <iostream>

#include "lib/graph/node_registry.h"
#include "lib/io/image_file.h"

namespace relume::nodes {

ImageWriter::ImageWriter(const graph::NodeConfig& config)
    : Node(config),
      pattern_(DeclareParam<std::string>("pattern", "out/{name}_{seq:06}.png", "",
                                         "file pattern; extension picks PNG or EXR")),
      only_name_(DeclareParam<std::string>("only_name", "", "", "only images of this name")) {
  DeclareInput<msgs::ImageMsg>(
      "image", [this](const auto& m) { OnImage(m); }, "images to save",
      graph::QueuePolicy::Blocking(8));
  const std::string probe = io::ExpandPattern(pattern_, "x", 0, 0);
  if (probe.find('{') != std::string::npos) {
    ThrowParamError("pattern", "unknown field in '" + pattern_ +
                                   "'; fields are {name} {seq} {seq:0N} {stamp} {stamp_ns}");
  }
  if (io::ExpandPattern(pattern_, "x", 0, 0) == io::ExpandPattern(pattern_, "x", 1, 1)) {
    ThrowParamError("pattern",
                    "'" + pattern_ + "' names every image the same; add {seq} or {stamp}");
  }
}

void ImageWriter::OnImage(const std::shared_ptr<const msgs::ImageMsg>& image) {
  if (!only_name_.empty() && image->name != only_name_) return;
  io::WriteImage(
      io::ExpandPattern(pattern_, image->name, image->header.seq, image->header.stamp_ns),
      image->image);
  ++written_;
}

void ImageWriter::OnEndOfStream() {
  std::cerr << "relume: " << Context() << ": wrote " << written_ << " images\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::ImageWriter, "image_writer",
                     "Saves ImageMsg streams as PNG or EXR files named by a pattern")
