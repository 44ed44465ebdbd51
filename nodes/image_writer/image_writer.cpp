#include "nodes/image_writer/image_writer.h"

#include <iostream>

#include "lib/graph/node_registry.h"
#include "lib/io/display.h"
#include "lib/io/image_file.h"

namespace relume::nodes {

ImageWriter::ImageWriter(const graph::NodeConfig& config) : Node(config) {
  params_.pattern = DeclareParam("pattern", params_.pattern, "",
                                 "fields {name} {seq} {seq:0N} {stamp} {stamp_ns}; .png: 8-bit "
                                 "(linear radiance sRGB-encoded), "
                                 ".exr: linear float");
  params_.only_name = DeclareParam("only_name", params_.only_name, "", "only images of this name");
  DeclareInput<msgs::ImageMsg>(
      "image", [this](const auto& m) { OnImage(m); }, "images to save",
      graph::QueuePolicy::Blocking(8));
  const std::string probe = io::ExpandPattern(params_.pattern, "x", 0, 0);
  if (probe.find('{') != std::string::npos) {
    ThrowParamError("pattern", "unknown field in '" + params_.pattern +
                                   "'; fields are {name} {seq} {seq:0N} {stamp} {stamp_ns}");
  }
  if (io::ExpandPattern(params_.pattern, "x", 0, 0) ==
      io::ExpandPattern(params_.pattern, "x", 1, 1)) {
    ThrowParamError("pattern",
                    "'" + params_.pattern + "' names every image the same; add {seq} or {stamp}");
  }
}

void ImageWriter::OnImage(const std::shared_ptr<const msgs::ImageMsg>& image) {
  if (!params_.only_name.empty() && image->name != params_.only_name) return;
  const std::string path =
      io::ExpandPattern(params_.pattern, image->name, image->header.seq, image->header.stamp_ns);
  // An 8-bit file of linear radiance is read as sRGB, as every viewer reads a PNG: encoded so,
  // it looks as the camera's frame does, where the linear codes looked dark and banded.
  if (!io::WritesFloat(path) && image->encoding == msgs::ImageEncoding::kBgrLinear32F) {
    io::WriteImage(path, io::ToDisplayBgr8(image->image, true));
  } else {
    io::WriteImage(path, image->image);
  }
  ++written_;
}

void ImageWriter::OnEndOfStream() {
  std::cerr << "relume: " << Context() << ": wrote " << written_ << " images\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::ImageWriter, "image_writer",
                     "Saves ImageMsg streams as PNG or EXR files named by a pattern")
