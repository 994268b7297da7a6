/// @brief Storage SOP class and transfer syntax lists, and the C-GET context plan.
#include "pacs/StorageContexts.h"

#include "dcmtk/config/osconfig.h"
#include "dcmtk/dcmdata/dcuid.h"

#include <algorithm>

namespace lightbox::pacs {

const std::vector<std::string>& defaultImageSopClasses() {
    static const std::vector<std::string> classes = {
        UID_CTImageStorage,
        UID_MRImageStorage,
        UID_EnhancedCTImageStorage,
        UID_EnhancedMRImageStorage,
        UID_SegmentationStorage,
        UID_LegacyConvertedEnhancedCTImageStorage,
        UID_LegacyConvertedEnhancedMRImageStorage,
        UID_EnhancedMRColorImageStorage,
        UID_XRayAngiographicImageStorage,
        UID_EnhancedXAImageStorage,
        UID_XRay3DAngiographicImageStorage,
        UID_PositronEmissionTomographyImageStorage,
        UID_EnhancedPETImageStorage,
        UID_LegacyConvertedEnhancedPETImageStorage,
    };
    return classes;
}

const std::vector<std::string>& uncompressedTransferSyntaxes() {
    static const std::vector<std::string> syntaxes = {
        UID_LittleEndianExplicitTransferSyntax,
        UID_LittleEndianImplicitTransferSyntax,
    };
    return syntaxes;
}

const std::vector<std::string>& compressedTransferSyntaxes() {
    // Lossless first: when contexts run short, these are the ones worth keeping as is.
    static const std::vector<std::string> syntaxes = {
        UID_JPEG2000LosslessOnlyTransferSyntax,
        UID_JPEGProcess14SV1TransferSyntax,
        UID_JPEGLSLosslessTransferSyntax,
        UID_RLELosslessTransferSyntax,
        UID_JPEGProcess14TransferSyntax,
        UID_DeflatedExplicitVRLittleEndianTransferSyntax,
        UID_JPEG2000TransferSyntax,
        UID_JPEGLSLossyTransferSyntax,
        UID_JPEGProcess1TransferSyntax,
        UID_JPEGProcess2_4TransferSyntax,
    };
    return syntaxes;
}

std::vector<ProposedContext> planStorageContexts(const std::vector<std::string>& reportedSopClasses,
                                                 std::size_t maxContexts) {
    std::vector<std::string> classes;
    auto addClass = [&](const std::string& uid) {
        if (dcmIsaStorageSOPClassUID(uid.c_str()) &&
            std::find(classes.begin(), classes.end(), uid) == classes.end())
            classes.push_back(uid);
    };
    for (const auto& uid : reportedSopClasses) addClass(uid);
    for (const auto& uid : defaultImageSopClasses()) addClass(uid);

    std::vector<ProposedContext> plan;
    for (const auto& ts : uncompressedTransferSyntaxes()) {
        for (const auto& uid : classes) {
            if (plan.size() >= maxContexts) return plan;
            plan.push_back({uid, {ts}});
        }
    }
    for (const auto& uid : classes) {
        for (const auto& ts : compressedTransferSyntaxes()) {
            if (plan.size() >= maxContexts) return plan;
            plan.push_back({uid, {ts}});
        }
    }
    return plan;
}

bool isValidUid(const std::string& uid) {
    if (uid.empty() || uid.size() > 64 || uid.front() == '.' || uid.back() == '.') return false;
    char prev = '.';
    for (char c : uid) {
        if (c == '.' && prev == '.') return false;
        if (c != '.' && (c < '0' || c > '9')) return false;
        prev = c;
    }
    return true;
}

}  // namespace lightbox::pacs
