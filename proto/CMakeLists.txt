fr_add_library(proto
  SOURCES messages.cc
  PUBLIC_DEPS fr::core)
