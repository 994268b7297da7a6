/// @brief Owning handles for GL textures and buffers (created with DSA, deleted once).
#pragma once

#include "gl/GlApi.h"

#include <array>
#include <cstddef>
#include <span>
#include <utility>

namespace lightbox::gl {

/// Movable owner of one GL object name; `Deleter` frees it.
template <void (*Deleter)(GLuint)>
class GlHandle {
public:
    GlHandle() = default;
    explicit GlHandle(GLuint id) : id_(id) {}
    ~GlHandle() { reset(); }
    GlHandle(GlHandle&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
    GlHandle& operator=(GlHandle&& o) noexcept {
        if (this != &o) {
            reset();
            id_ = std::exchange(o.id_, 0);
        }
        return *this;
    }
    GlHandle(const GlHandle&) = delete;
    GlHandle& operator=(const GlHandle&) = delete;
    GLuint id() const { return id_; }
    explicit operator bool() const { return id_ != 0; }
    void reset() {
        if (id_) Deleter(id_);
        id_ = 0;
    }

private:
    GLuint id_ = 0;
};

void deleteTexture(GLuint id);
void deleteBuffer(GLuint id);

/// An immutable-storage texture of one level (no mipmaps: the octree is the level of detail).
class Texture {
public:
    Texture() = default;
    /// target GL_TEXTURE_2D (size[2] ignored) or GL_TEXTURE_3D; internalFormat e.g. GL_R16.
    Texture(GLenum target, GLenum internalFormat, std::array<int, 3> size);
    GLuint id() const { return handle_.id(); }
    GLenum target() const { return target_; }
    GLenum internalFormat() const { return format_; }
    const std::array<int, 3>& size() const { return size_; }
    /// GL_LINEAR or GL_NEAREST for both minification and magnification; clamp to edge.
    void setFilter(GLenum filter);
    /// Reads the whole level back (format/type as glGetTextureImage takes them).
    void read(GLenum format, GLenum type, std::span<std::byte> out) const;

private:
    GlHandle<deleteTexture> handle_;
    GLenum target_ = 0, format_ = 0;
    std::array<int, 3> size_{0, 0, 0};
};

/// An immutable-storage buffer, updatable from the CPU (GL_DYNAMIC_STORAGE_BIT).
class Buffer {
public:
    Buffer() = default;
    explicit Buffer(std::size_t bytes, const void* data = nullptr);
    GLuint id() const { return handle_.id(); }
    std::size_t size() const { return size_; }
    void write(std::size_t offset, std::span<const std::byte> data);
    void read(std::size_t offset, std::span<std::byte> out) const;
    void bindBase(GLenum target, GLuint index) const;

private:
    GlHandle<deleteBuffer> handle_;
    std::size_t size_ = 0;
};

}  // namespace lightbox::gl
