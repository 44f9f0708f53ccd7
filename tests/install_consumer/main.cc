// Links the installed libraries: the options of the server and the client validate, and the
// core statistics run.
#include <cstdio>

#include "core/statistics.h"
#include "remote_server/streaming/server_app.h"
#include "user_client/client_app.h"

int main() {
  if (!fr::ServerAppOptions{}.Validate().ok() || !fr::ClientAppOptions{}.Validate().ok()) {
    std::fprintf(stderr, "default options do not validate\n");
    return 1;
  }
  std::printf("median %.1f\n", fr::Median({3, 1, 2}));
  return fr::Median({3, 1, 2}) == 2.0 ? 0 : 1;
}
