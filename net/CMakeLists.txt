# Networking pieces shared by the server and the client: plain-or-TLS byte streams, TLS
# contexts (OpenSSL), TCP options and TCP_INFO, secrets and tokens.
fr_add_library(net
  SOURCES address.cc auth_tokens.cc tcp_socket.cc tls.cc secrets.cc
  PUBLIC_DEPS fr::core Boost::headers OpenSSL::SSL OpenSSL::Crypto Threads::Threads)

# The link emulator of the tests and benchmarks (network namespace, tbf, delay relay).
fr_add_library(link_emulator
  SOURCES link_emulator.cc
  PUBLIC_DEPS fr::core Boost::headers Threads::Threads)
