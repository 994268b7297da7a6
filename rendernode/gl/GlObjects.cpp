/// @brief GL texture and buffer owners.
#include "gl/GlObjects.h"

#include "gl/GlError.h"

#include <string>

namespace lightbox::gl {

void deleteTexture(GLuint id) {
    glDeleteTextures(1, &id);
}
void deleteBuffer(GLuint id) {
    glDeleteBuffers(1, &id);
}

Texture::Texture(GLenum target, GLenum internalFormat, std::array<int, 3> size)
    : target_(target), format_(internalFormat), size_(size) {
    GLuint id = 0;
    glCreateTextures(target, 1, &id);
    handle_ = GlHandle<deleteTexture>(id);
    if (target == GL_TEXTURE_3D)
        glTextureStorage3D(id, 1, internalFormat, size[0], size[1], size[2]);
    else
        glTextureStorage2D(id, 1, internalFormat, size[0], size[1]);
    checkGlError(("creating a " + std::to_string(size[0]) + "x" + std::to_string(size[1]) +
                  (target == GL_TEXTURE_3D ? "x" + std::to_string(size[2]) : "") + " texture")
                     .c_str());
    glTextureParameteri(id, GL_TEXTURE_MAX_LEVEL, 0);
    glTextureParameteri(id, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTextureParameteri(id, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTextureParameteri(id, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
    setFilter(GL_NEAREST);
}

void Texture::setFilter(GLenum filter) {
    glTextureParameteri(id(), GL_TEXTURE_MIN_FILTER, static_cast<GLint>(filter));
    glTextureParameteri(id(), GL_TEXTURE_MAG_FILTER, static_cast<GLint>(filter));
}

void Texture::read(GLenum format, GLenum type, std::span<std::byte> out) const {
    // Image stores from compute shaders become visible to readback only after this barrier.
    glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glGetTextureImage(id(), 0, format, type, static_cast<GLsizei>(out.size()), out.data());
    checkGlError("reading a texture back");
}

Buffer::Buffer(std::size_t bytes, const void* data) : size_(bytes) {
    GLuint id = 0;
    glCreateBuffers(1, &id);
    handle_ = GlHandle<deleteBuffer>(id);
    glNamedBufferStorage(id, static_cast<GLsizeiptr>(bytes), data, GL_DYNAMIC_STORAGE_BIT);
    checkGlError(("creating a buffer of " + std::to_string(bytes) + " bytes").c_str());
}

void Buffer::write(std::size_t offset, std::span<const std::byte> data) {
    if (offset + data.size() > size_) throw GlError("buffer write past its end");
    glNamedBufferSubData(id(), static_cast<GLintptr>(offset), static_cast<GLsizeiptr>(data.size()),
                         data.data());
    checkGlError("writing a buffer");
}

void Buffer::read(std::size_t offset, std::span<std::byte> out) const {
    if (offset + out.size() > size_) throw GlError("buffer read past its end");
    // Reads after compute writes need the writes made visible first.
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT);
    glGetNamedBufferSubData(id(), static_cast<GLintptr>(offset),
                            static_cast<GLsizeiptr>(out.size()), out.data());
    checkGlError("reading a buffer back");
}

void Buffer::bindBase(GLenum target, GLuint index) const {
    glBindBufferBase(target, index, id());
}

}  // namespace lightbox::gl
