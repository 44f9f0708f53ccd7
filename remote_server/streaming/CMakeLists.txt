# Streaming: the scene producer, per-client sessions and admission, rate control, the shared
# encoder, the block map and its delta frames, the TCP/TLS server.
fr_add_library(streaming
  SOURCES
    admission.cc
    connection.cc
    connection_ledger.cc
    delta_frame_builder.cc
    delta_map.cc
    frame_encoder.cc
    map_blocks.cc
    rate_controller.cc
    scene_producer.cc
    server_app.cc
    session.cc
    stream_server.cc
  PUBLIC_DEPS fr::objects fr::reconstruction fr::sources fr::core fr::proto fr::codec fr::foveation
              fr::net Boost::headers Threads::Threads
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
