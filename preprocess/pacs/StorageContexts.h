/// @brief Which storage SOP classes and transfer syntaxes we negotiate for received instances.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace lightbox::pacs {

/// One presentation context to propose: an abstract syntax and the transfer syntaxes that
/// the peer may choose from (it picks exactly one).
struct ProposedContext {
    std::string abstractSyntax;
    std::vector<std::string> transferSyntaxes;
};

/// CT, MR, PET, angiography (plain, enhanced, legacy converted) and segmentation storage.
const std::vector<std::string>& defaultImageSopClasses();

/// Explicit and Implicit VR Little Endian: every peer can send one of these.
const std::vector<std::string>& uncompressedTransferSyntaxes();

/// Deflate, RLE, JPEG (baseline, extended, lossless), JPEG-LS and JPEG 2000.
const std::vector<std::string>& compressedTransferSyntaxes();

/// Contexts for receiving C-STOREs in a C-GET. The peer accepts one transfer syntax per
/// context and sends a file unchanged only when its syntax was accepted, so every transfer
/// syntax gets its own context. The reported SOP classes (SOPClassesInStudy, when the PACS
/// tells) come first, then the defaults. Every class gets its uncompressed contexts first
/// (Explicit LE, then Implicit LE); compressed contexts are then added class by class while
/// maxContexts allows. Non-storage UIDs in reportedSopClasses are ignored.
std::vector<ProposedContext> planStorageContexts(const std::vector<std::string>& reportedSopClasses,
                                                 std::size_t maxContexts);

/// True for 1 to 64 characters of digits and dots with no empty component. Lenient about
/// leading zeros (some vendors write them); strict enough to be a safe file name and to
/// keep wildcards out of a retrieve.
bool isValidUid(const std::string& uid);

}  // namespace lightbox::pacs
