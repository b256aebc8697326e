#include "robot/tcp_socket.h"

#include "robot/robot.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>

namespace hyperservo {

namespace {

std::string address(const std::string& host, int port) { return host + ":" + std::to_string(port); }

int timeoutMs(double seconds) { return seconds <= 0 ? 0 : static_cast<int>(seconds * 1000.0 + 0.5); }

}  // namespace

TcpSocket::~TcpSocket() { close(); }

TcpSocket::TcpSocket(TcpSocket&& other) noexcept : fd_(other.fd_), peer_(std::move(other.peer_)) { other.fd_ = -1; }

TcpSocket& TcpSocket::operator=(TcpSocket&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = other.fd_;
    peer_ = std::move(other.peer_);
    other.fd_ = -1;
  }
  return *this;
}

TcpSocket TcpSocket::connectTo(const std::string& host, int port, double timeoutSeconds) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found) != 0 || !found) {
    throw RobotError(address(host, port) + ": cannot resolve the host name");
  }
  const int fd = ::socket(found->ai_family, found->ai_socktype | SOCK_CLOEXEC, found->ai_protocol);
  if (fd < 0) {
    freeaddrinfo(found);
    throw RobotError(address(host, port) + ": socket: " + std::strerror(errno));
  }
  const int flags = fcntl(fd, F_GETFL, 0);
  fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  int rc = ::connect(fd, found->ai_addr, found->ai_addrlen);
  freeaddrinfo(found);
  if (rc < 0 && errno == EINPROGRESS) {
    pollfd waiter{fd, POLLOUT, 0};
    rc = ::poll(&waiter, 1, timeoutMs(timeoutSeconds));
    if (rc == 0) {
      ::close(fd);
      throw RobotError(address(host, port) + ": no answer within " + std::to_string(timeoutSeconds) + " s");
    }
    int error = 0;
    socklen_t length = sizeof error;
    getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &length);
    if (error != 0) {
      ::close(fd);
      throw RobotError(address(host, port) + ": " + std::strerror(error));
    }
  } else if (rc < 0) {
    const int error = errno;
    ::close(fd);
    throw RobotError(address(host, port) + ": " + std::strerror(error));
  }
  fcntl(fd, F_SETFL, flags);
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return TcpSocket(fd, address(host, port));
}

void TcpSocket::sendAll(const std::vector<std::uint8_t>& bytes) {
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    if (fd_ < 0) throw RobotError(peer_ + ": not connected");
    const ssize_t written = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (written < 0) {
      if (errno == EINTR) continue;
      throw RobotError(peer_ + ": send: " + std::strerror(errno));
    }
    sent += static_cast<std::size_t>(written);
  }
}

void TcpSocket::sendAll(const std::string& text) { sendAll(std::vector<std::uint8_t>(text.begin(), text.end())); }

std::size_t TcpSocket::receiveSome(std::uint8_t* buffer, std::size_t capacity, double timeoutSeconds) {
  if (fd_ < 0) throw RobotError(peer_ + ": not connected");
  pollfd waiter{fd_, POLLIN, 0};
  const int rc = ::poll(&waiter, 1, timeoutMs(timeoutSeconds));
  if (rc == 0) return 0;
  if (rc < 0) {
    if (errno == EINTR) return 0;
    throw RobotError(peer_ + ": poll: " + std::strerror(errno));
  }
  const ssize_t received = ::recv(fd_, buffer, capacity, 0);
  if (received == 0) throw RobotError(peer_ + ": the connection was closed by the other side");
  if (received < 0) {
    if (errno == EINTR || errno == EAGAIN) return 0;
    throw RobotError(peer_ + ": receive: " + std::strerror(errno));
  }
  return static_cast<std::size_t>(received);
}

void TcpSocket::shutdown() {
  if (fd_ >= 0) ::shutdown(fd_, SHUT_RDWR);
}

void TcpSocket::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

TcpListener::TcpListener(const std::string& host, int port) : address_(address(host, port)) {
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw RobotError(address_ + ": socket: " + std::strerror(errno));
  const int one = 1;
  setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &address.sin_addr) != 1) {
    ::close(fd_);
    throw RobotError(address_ + ": expected an IPv4 address to listen on");
  }
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) < 0 || ::listen(fd_, 4) < 0) {
    const int error = errno;
    ::close(fd_);
    throw RobotError(address_ + ": cannot listen: " + std::strerror(error));
  }
  socklen_t length = sizeof address;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
  port_ = ntohs(address.sin_port);
}

TcpListener::~TcpListener() { close(); }

TcpSocket TcpListener::accept(double timeoutSeconds) {
  if (fd_ < 0) return {};
  pollfd waiter{fd_, POLLIN, 0};
  if (::poll(&waiter, 1, timeoutMs(timeoutSeconds)) <= 0) return {};
  sockaddr_in peer{};
  socklen_t length = sizeof peer;
  const int fd = ::accept4(fd_, reinterpret_cast<sockaddr*>(&peer), &length, SOCK_CLOEXEC);
  if (fd < 0) return {};
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  char text[INET_ADDRSTRLEN] = {0};
  inet_ntop(AF_INET, &peer.sin_addr, text, sizeof text);
  return TcpSocket(fd, std::string(text) + ":" + std::to_string(ntohs(peer.sin_port)));
}

void TcpListener::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

}  // namespace hyperservo
