/// @brief Errors the control API maps to HTTP statuses (one-line messages).
#pragma once

#include <stdexcept>
#include <string>

namespace lightbox::web {

/// Bad account, session or file state (corrupt accounts.json, unwritable audit log, ...).
class WebError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Thrown by a ControlBackend for an unknown dataset, node, output or job: answered 404.
class NotFoundError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Thrown by a ControlBackend for a request it refuses (bad query, busy node, ...): 400.
class BadRequestError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Thrown by a ControlBackend when the request conflicts with current state: 409.
class ConflictError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace lightbox::web
