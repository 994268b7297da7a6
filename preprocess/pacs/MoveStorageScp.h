/// @brief The storage SCP that receives a C-MOVE's sub-operations, on its own thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

struct T_ASC_Network;
struct T_ASC_Association;
struct T_DIMSE_C_StoreRQ;

namespace lightbox::pacs {

class InstanceSink;

/// Listens on a port for the PACS's storage associations (called AET must be ours), accepts
/// every storage SOP class in every transfer syntax DCMTK knows, and hands each instance to
/// the sink. Built on dcmnet's ASC/DIMSE calls rather than DcmSCP because DcmSCP can only
/// stop between associations, and PACSes (Orthanc among them) keep theirs open for a while
/// after the last C-STORE: here an idle association is aborted as soon as stop() is called.
class MoveStorageScp {
public:
    /// Opens the port now, so a busy or forbidden port is a PacsError here and not a silent
    /// failure later. port 0 picks a free one.
    MoveStorageScp(std::string aet, std::uint16_t port, int timeoutSeconds, InstanceSink& sink);
    ~MoveStorageScp();
    MoveStorageScp(const MoveStorageScp&) = delete;
    MoveStorageScp& operator=(const MoveStorageScp&) = delete;

    std::uint16_t port() const { return port_; }
    /// Ends the current association once it is idle (or at the next command when abortNow),
    /// then the thread. Idempotent.
    void stop(bool abortNow = false);

private:
    void run();
    void serve(T_ASC_Association* assoc);
    bool store(T_ASC_Association* assoc, unsigned char presId, T_DIMSE_C_StoreRQ& request);

    const std::string aet_;
    const int timeoutSeconds_;
    InstanceSink& sink_;
    std::uint16_t port_ = 0;
    T_ASC_Network* network_ = nullptr;
    std::atomic<bool> stop_{false};
    std::atomic<bool> abort_{false};
    std::thread thread_;
};

}  // namespace lightbox::pacs
