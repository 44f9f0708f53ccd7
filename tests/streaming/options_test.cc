// The server's options: defaults valid, nonsense refused by name.
#include <gtest/gtest.h>

#include "remote_server/streaming/server_app.h"

namespace fr {
namespace {

TEST(ServerOptionsTest, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(SceneProducerOptions{}.Validate().ok());
  EXPECT_TRUE(ServerAppOptions{}.Validate().ok());
  ServerAppOptions o;
  o.producer.projection.stride = 0;
  EXPECT_NE(o.Validate().message().find("stride"), std::string::npos);
  o = {};
  o.object_pipeline.detector.model_path = "model.onnx";  // without objects
  EXPECT_NE(o.Validate().message().find("--objects"), std::string::npos);
  o = {};
  o.server.delta_map.encode_share_of_frame = 1.5;  // more than the frame interval
  EXPECT_NE(o.Validate().message().find("encode share"), std::string::npos);
  o = {};
  o.producer.scene = SceneMode::kMap;
  o.producer.fusion.map.stable_confidence = 0.0f;
  EXPECT_NE(o.Validate().message().find("stable_confidence"), std::string::npos);
  // RunServer refuses before it opens the source.
  o.source_uri = "tum:/nonexistent";
  EXPECT_NE(RunServer(o).message().find("stable_confidence"), std::string::npos);
}

}  // namespace
}  // namespace fr
