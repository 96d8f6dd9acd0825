#pragma once
// A request the running system refuses, with the gRPC status it maps to and a reason for the
// client. Thrown by Runtime and ModelRegistry; the gRPC layer turns it into a Status.
#include <stdexcept>
#include <string>

namespace flowput::server {

class RequestError : public std::runtime_error {
 public:
  enum class Code { invalid_argument, not_found, already_exists, failed_precondition, unimplemented, resource_exhausted, internal };
  RequestError(Code code, const std::string& reason) : std::runtime_error(reason), code_(code) {}
  Code code() const { return code_; }

 private:
  Code code_;
};

}  // namespace flowput::server
