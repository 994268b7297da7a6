/// @brief lightbox-ingest: DICOM folders, PACS studies and research volumes into brick stores.
#include "app/IngestProgress.h"
#include "app/NiftiExport.h"
#include "dicom/DicomPatientStudy.h"
#include "dicom/DicomSeries.h"
#include "labels/LabelFiles.h"
#include "labels/LabelSurfaces.h"
#include "lightbox/brick/AtomicFile.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/brick/StoreVerifier.h"
#include "octree/OctreeBuilder.h"
#include "pacs/PacsClient.h"
#include "volume/VolumeFiles.h"

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <malloc.h>
#include <cstdio>
#include <fstream>
#include <thread>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace lightbox;

namespace {

std::atomic<bool> interrupted{false};
extern "C" void onSignal(int) { interrupted = true; }

struct Interrupted : std::runtime_error {
    Interrupted() : std::runtime_error("interrupted; no store was written") {}
};

std::string oneLine(std::string s) {
    for (auto& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

/// "512M", "2G", "300000k" or plain MiB.
std::uint64_t parseMemory(const std::string& text) {
    std::size_t used = 0;
    double v = 0;
    try {
        v = std::stod(text, &used);
    } catch (...) {
        throw volume::InputError("--memory-limit '" + text + "' is not a size such as 512M or 2G");
    }
    const std::string unit = text.substr(used);
    double mult = 1 << 20;
    if (unit == "k" || unit == "K") mult = 1 << 10;
    else if (unit == "g" || unit == "G") mult = double(1 << 30);
    else if (!unit.empty() && unit != "m" && unit != "M")
        throw volume::InputError("--memory-limit '" + text + "' has an unknown unit");
    if (!(v > 0)) throw volume::InputError("--memory-limit must be positive");
    return static_cast<std::uint64_t>(v * mult);
}

/// Resident set size of this process now, from /proc/self/statm.
std::uint64_t residentBytes() {
    std::ifstream f("/proc/self/statm");
    std::uint64_t pages = 0, resident = 0;
    f >> pages >> resident;
    return resident * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
}

struct BuildArgs {
    std::string output;
    std::string labels;
    double surfaceOpening = labels::kDefaultSurfaceOpeningVoxels;
    bool noSurfaces = false;
    int brick = 32;
    bool noGradients = false;
    int zstdLevel = 1;
    int gradientZstdLevel = -5;
    bool noShuffle = false;
    std::string memoryLimit;
    int threads = 0;
    std::string progress = "auto";
    std::string patientInfo;
};

void addBuildOptions(CLI::App& app, BuildArgs& a) {
    app.add_option("-o,--output", a.output, "Brick store to write (e.g. ct.lbx)")->required();
    app.add_option("--labels", a.labels, "Label map on the same grid (NRRD, NIfTI, DICOM-SEG)");
    app.add_option("--surface-opening", a.surfaceOpening,
                   "With --labels: radius in voxels of the opening that smooths each label's "
                   "surface (default 2; parts thinner than twice it vanish; 0: the mask's own)")
        ->check(CLI::Range(0.0, 64.0));
    app.add_flag("--no-surfaces", a.noSurfaces, "With --labels: leave out the surface channel");
    app.add_option("--brick", a.brick, "Brick size in voxels: 16, 32 or 64")
        ->check(CLI::IsMember({16, 32, 64}));
    app.add_flag("--no-gradients", a.noGradients, "Leave out the gradient channel");
    app.add_option("--zstd-level", a.zstdLevel, "zstd level per blob")->check(CLI::Range(-7, 19));
    app.add_option("--gradient-zstd-level", a.gradientZstdLevel,
                   "zstd level for the gradient channel (default: -5, the fast mode)")
        ->check(CLI::Range(-7, 19));
    app.add_flag("--no-shuffle", a.noShuffle, "Compress without the byte-shuffle filter");
    app.add_option("--memory-limit", a.memoryLimit, "Bound on working memory, e.g. 512M or 2G");
    app.add_option("--threads", a.threads, "Worker threads (default: all cores)");
    app.add_option("--progress", a.progress, "auto | bar | json | none")
        ->check(CLI::IsMember({"auto", "bar", "json", "none"}));
    app.add_option("--patient-info", a.patientInfo,
                   "DICOM input: also write the patient and study identity here (JSON, mode 600) "
                   "for lightbox-server; the store itself never carries it");
}

/// The patient/study sidecar of a DICOM store: temp file (mode 600) + rename, like the store.
/// It holds what identifies the patient, the study and the series, UIDs included: the store
/// goes to every render node and carries none of it.
void writePatientInfo(const fs::path& dicomInput, const std::vector<std::string>& seriesUids,
                      const BuildArgs& a) {
    if (a.patientInfo.empty()) return;
    for (const auto& s : dicom::scanDicomFolder(dicomInput)) {
        if (s.files.empty() ||
            std::find(seriesUids.begin(), seriesUids.end(), s.seriesUid) == seriesUids.end())
            continue;
        std::error_code ec;
        const auto p = dicom::readPatientStudy(
            s.files.front(), fs::is_directory(dicomInput, ec) ? dicomInput : fs::path{});
        const nlohmann::json j = {{"name", p.patientName},          {"id", p.patientId},
                                  {"birth_date", p.birthDate},      {"sex", p.sex},
                                  {"study_date", p.studyDate},      {"study_description", p.studyDescription},
                                  {"accession", p.accession},       {"study_uid", p.studyUid},
                                  {"series_uids", seriesUids},      {"series_description", s.description}};
        try {  // mode 600: it names the patient
            brick::writeFileAtomically(a.patientInfo, j.dump(2) + "\n", 0600);
        } catch (const std::runtime_error& e) {
            throw volume::InputError(e.what());
        }
        return;
    }
    throw volume::InputError("the ingested series was not found again for --patient-info");
}

ingest::ProgressStyle progressStyle(const std::string& s) {
    if (s == "bar") return ingest::ProgressStyle::Bar;
    if (s == "json") return ingest::ProgressStyle::Json;
    if (s == "none") return ingest::ProgressStyle::None;
    return ingest::ProgressStyle::Auto;
}

bool looksLikeDicomFile(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    char buf[132] = {};
    f.read(buf, sizeof buf);
    return f.gcount() == 132 && std::string_view(buf + 128, 4) == "DICM";
}

std::unique_ptr<volume::VolumeSource> openInput(const fs::path& input,
                                                const std::optional<std::string>& series,
                                                bool resample) {
    std::error_code ec;
    if (!fs::exists(input, ec)) throw volume::InputError(input.string() + ": no such file or folder");
    const std::string ext = volume::volumeExtension(input);
    if (fs::is_directory(input) || ext == ".dcm" || ext == ".dicom" ||
        (ext.empty() && looksLikeDicomFile(input)))
        return dicom::openDicomSeries(input, {series, resample});
    if (series) throw volume::InputError("--series applies to DICOM input only");
    if (resample) throw volume::InputError("--resample applies to DICOM input only");
    return volume::openVolumeFile(input);
}

double seconds(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int buildStore(volume::VolumeSource& source, const BuildArgs& a, ingest::IngestProgress& progress,
               std::chrono::steady_clock::time_point t0) {
    std::unique_ptr<volume::LabelSource> labels;
    if (!a.labels.empty()) labels = labels::openLabelFile(a.labels, source.info().geometry);
    const fs::path out = a.output;
    const std::uint64_t limit = a.memoryLimit.empty() ? 0 : parseMemory(a.memoryLimit);
    if (out.has_parent_path() && !fs::is_directory(out.parent_path()))
        throw volume::InputError("output folder " + out.parent_path().string() + " does not exist");
    if (fs::is_directory(out)) throw volume::InputError(out.string() + " is a folder; give a file name");

    octree::OctreeBuildOptions opt;
    opt.brickSize = a.brick;
    opt.gradients = !a.noGradients;
    opt.encoding.zstdLevel = a.zstdLevel;
    opt.encoding.shuffle = !a.noShuffle;
    opt.gradientEncoding.zstdLevel = a.gradientZstdLevel;
    opt.threads = a.threads;
    // The label surfaces are level sets held through the build: their memory follows the
    // objects' surface area, and counts against the limit before the slabs' share is set. The
    // finished grids are checked against the limit after each label; OpenVDB's meshing while a
    // label is built is transient and not bounded by it.
    std::unique_ptr<octree::SurfaceSource> surfaces;
    if (labels && !a.noSurfaces) {
        labels::SurfaceBuildOptions so;
        so.openingRadiusVoxels = a.surfaceOpening;
        so.levelCount = brick::OctreeLayout(source.info().geometry.dims, a.brick).levelCount();
        if (limit) {
            const std::uint64_t held = residentBytes();
            so.memoryLimit = limit > held ? limit - held : 1;
        }
        surfaces = labels::buildLabelSurfaces(*labels, so);
    }
    if (limit) {
        // The limit is on the whole process: what the program already holds (libraries, DICOM
        // dictionary, the source's index) is not the builder's to spend.
        const std::uint64_t held = residentBytes();
        if (limit <= held + (4u << 20))
            throw volume::InputError("--memory-limit " + a.memoryLimit + " is below what the program " +
                                     (surfaces ? "and the label surfaces " : "") + "already hold (" +
                                     std::to_string(held >> 20) + " MiB)");
        opt.memoryLimit = limit - held;
    }
    opt.createdBy = "lightbox-ingest " LIGHTBOX_VERSION;
    opt.progress = [&](const octree::BuildProgress& p) {
        if (interrupted) throw Interrupted();
        progress.build(p);
    };
    const auto sum = octree::buildOctree(source, labels.get(), out, opt, surfaces.get());
    const double t = seconds(t0);
    const auto& m = sum.metadata;
    const auto& g = m.geometry;
    const double ratio = sum.storeBytes ? double(sum.sourceBytes) / double(sum.storeBytes) : 0;
    nlohmann::json done = {{"event", "done"},
                           {"store", out.string()},
                           {"dims", g.dims},
                           {"spacing", g.spacing},
                           {"dtype", brick::scalarTypeName(m.scalarType)},
                           {"modality", m.modality},
                           {"levels", brick::OctreeLayout(g.dims, m.brickSize).levelCount()},
                           {"bricks", sum.bricks},
                           {"constantBlobs", sum.constantBlobs},
                           {"sourceBytes", sum.sourceBytes},
                           {"storeBytes", sum.storeBytes},
                           {"seconds", t}};
    progress.finish(done.dump());
    if (a.progress != "json") {
        std::printf("store     %s  (%.1f MiB, %.2f:1 against the source voxels)\n", out.c_str(),
                    double(sum.storeBytes) / (1 << 20), ratio);
        std::printf("volume    %lld x %lld x %lld %s, spacing %.4g x %.4g x %.4g mm, %s%s\n",
                    (long long)g.dims[0], (long long)g.dims[1], (long long)g.dims[2],
                    std::string(brick::scalarTypeName(m.scalarType)).c_str(), g.spacing[0],
                    g.spacing[1], g.spacing[2], m.modality.empty() ? "?" : m.modality.c_str(),
                    m.units.empty() ? "" : (" (" + m.units + ")").c_str());
        std::printf("values    %g .. %g%s\n", m.realValue(m.storedMin), m.realValue(m.storedMax),
                    m.units.empty() ? "" : (" " + m.units).c_str());
        std::printf("octree    %d levels of %d^3 bricks, %lld bricks, %lld constant blobs%s%s\n",
                    done["levels"].get<int>(), m.brickSize, (long long)sum.bricks,
                    (long long)sum.constantBlobs, m.hasGradient ? ", gradients" : "",
                    m.hasLabels ? ", labels" : "");
        if (m.hasSurfaces)
            std::printf("surfaces  %zu of %zu labels, opened by %g voxels\n",
                        m.surfaceLabels.size(), m.labels.size(), m.surfaceOpeningVoxels);
        std::printf("time      %.2f s, %.1f MB/s of source voxels\n", t,
                    double(sum.sourceBytes) / 1e6 / t);
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    // Slices and blobs are large, short-lived and of few sizes: keeping them on the heap rather
    // than in fresh mmaps saves a page fault and a zero-fill per 4 KiB.
    ::mallopt(M_MMAP_THRESHOLD, 64 << 20);
    ::mallopt(M_TRIM_THRESHOLD, 128 << 20);
    // stdout carries summaries and --progress json; logs go to stderr.
    spdlog::set_default_logger(spdlog::stderr_color_st("lightbox"));
    spdlog::set_level(spdlog::level::warn);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    CLI::App app{"lightbox-ingest: turns DICOM series, PACS studies and research volumes into "
                 "Lightbox brick stores"};
    app.require_subcommand(0, 1);
    bool verbose = false;
    app.add_flag("-v,--verbose", verbose, "Log what the readers find (to stderr)");

    std::string input, series;
    bool resample = false;
    BuildArgs build;
    app.add_option("input", input,
                   "DICOM folder or file, NIfTI/NRRD/MHA/VDB file, or .raw with its .json sidecar");
    app.add_option("--series", series, "SeriesInstanceUID to ingest (default: the largest volume)");
    app.add_flag("--resample", resample,
                 "Resample missing slices, uneven spacing or gantry tilt instead of refusing");
    addBuildOptions(app, build);
    // The build options are required only when ingesting, not for subcommands.
    app.get_option("--output")->required(false);

    auto* pacsCmd = app.add_subcommand("pacs", "Query a PACS (C-FIND), retrieve (C-GET/C-MOVE), ingest");
    pacs::PacsEndpoint ep;
    std::string study, pacsSeries, method = "get", keepFolder;
    std::uint16_t storePort = 0;
    pacsCmd->add_option("--host", ep.host, "PACS host")->required();
    pacsCmd->add_option("--port", ep.port, "PACS DICOM port")->required();
    pacsCmd->add_option("--aet", ep.callingAet, "Our AE title")->required();
    pacsCmd->add_option("--called-aet", ep.calledAet, "The PACS AE title")->required();
    pacsCmd->add_option("--study", study, "StudyInstanceUID")->required();
    pacsCmd->add_option("--series", pacsSeries, "SeriesInstanceUID (default: the largest volume)");
    pacsCmd->add_option("--method", method, "get (C-GET) or move (C-MOVE to our storage SCP)")
        ->check(CLI::IsMember({"get", "move"}));
    pacsCmd->add_option("--store-port", storePort, "Port of our storage SCP for C-MOVE");
    pacsCmd->add_option("--timeout", ep.timeoutSeconds, "Network timeout in seconds");
    pacsCmd->add_option("--keep", keepFolder, "Keep the retrieved DICOM files in this folder");
    pacsCmd->add_flag("--resample", resample, "As for folder ingest");
    addBuildOptions(*pacsCmd, build);

    auto* findCmd = app.add_subcommand(
        "pacs-find", "Query a PACS (C-FIND, study then series level); print one JSON row per series");
    pacs::PacsEndpoint findEp;
    pacs::StudyQuery findQuery;
    findCmd->add_option("--host", findEp.host, "PACS host")->required();
    findCmd->add_option("--port", findEp.port, "PACS DICOM port")->required();
    findCmd->add_option("--aet", findEp.callingAet, "Our AE title")->required();
    findCmd->add_option("--called-aet", findEp.calledAet, "The PACS AE title")->required();
    findCmd->add_option("--timeout", findEp.timeoutSeconds, "Network timeout in seconds");
    findCmd->add_option("--patient-id", findQuery.patientId, "PatientID");
    findCmd->add_option("--patient-name", findQuery.patientName, "PatientName (DICOM wildcards * ?)");
    findCmd->add_option("--study-date", findQuery.studyDate, "StudyDate or range, e.g. 20200101-");
    findCmd->add_option("--study", findQuery.studyUid, "StudyInstanceUID");
    findCmd->add_option("--modality", findQuery.modality, "ModalitiesInStudy, e.g. CT");

    auto* infoCmd = app.add_subcommand("info", "Print a store's metadata as JSON");
    std::string storePath;
    infoCmd->add_option("store", storePath, "Brick store")->required();
    auto* verifyCmd = app.add_subcommand("verify", "Check every checksum, aprons and the octree");
    verifyCmd->add_option("store", storePath, "Brick store")->required();
    auto* extractCmd = app.add_subcommand("extract", "Decode one level to NIfTI");
    int level = 0;
    std::string extractOut, channel = "scalar";
    extractCmd->add_option("store", storePath, "Brick store")->required();
    extractCmd->add_option("--level", level, "Octree level (0 = full resolution)");
    extractCmd->add_option("-o,--output", extractOut, "NIfTI file to write (.nii)")->required();
    extractCmd->add_option("--channel", channel, "scalar or label")
        ->check(CLI::IsMember({"scalar", "label"}));
    auto* seriesCmd = app.add_subcommand("series", "List the DICOM image series under a folder");
    std::string scanPath;
    seriesCmd->add_option("folder", scanPath, "DICOM folder or file")->required();

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }

    if (verbose) spdlog::set_level(spdlog::level::info);
    const auto t0 = std::chrono::steady_clock::now();
    try {
        if (*infoCmd) {
            brick::BrickStoreReader r(storePath);
            auto j = brick::toJson(r.metadata());
            j["file"] = {{"bytes", r.fileSize()}, {"nodes", r.nodes().size()}};
            std::printf("%s\n", j.dump(2).c_str());
            return 0;
        }
        if (*verifyCmd) {
            brick::BrickStoreReader r(storePath);
            ingest::IngestProgress progress(ingest::ProgressStyle::Auto);
            const auto rep = brick::verifyStore(r, [&](std::size_t d, std::size_t t) {
                progress.stage("verify", static_cast<std::int64_t>(d), static_cast<std::int64_t>(t));
            });
            for (const auto& p : rep.problems) std::fprintf(stderr, "%s\n", oneLine(p).c_str());
            std::printf("%s\n", nlohmann::json({{"ok", rep.ok()},
                                                {"nodes", rep.nodesChecked},
                                                {"blobs", rep.blobsChecked},
                                                {"problems", rep.problems.size()}})
                                    .dump()
                                    .c_str());
            return rep.ok() ? 0 : 3;
        }
        if (*extractCmd) {
            brick::BrickStoreReader r(storePath);
            ingest::exportNifti(r, level,
                                channel == "label" ? brick::Channel::Label : brick::Channel::Scalar,
                                extractOut);
            return 0;
        }
        if (*findCmd) {
            nlohmann::json rows = nlohmann::json::array();
            for (const auto& st : pacs::findStudies(findEp, findQuery))
                for (const auto& se : pacs::findSeries(findEp, st.studyUid))
                    rows.push_back({{"study_uid", st.studyUid},
                                    {"series_uid", se.seriesUid},
                                    {"patient_name", st.patientName},
                                    {"patient_id", st.patientId},
                                    {"study_date", st.studyDate},
                                    {"study_description", st.description},
                                    {"series_description", se.description},
                                    {"series_number", se.seriesNumber},
                                    {"modality", se.modality},
                                    {"instances", se.instances}});
            std::printf("%s\n", nlohmann::json({{"results", rows}}).dump().c_str());
            return 0;
        }
        if (*seriesCmd) {
            nlohmann::json list = nlohmann::json::array();
            for (const auto& s : dicom::scanDicomFolder(scanPath))
                list.push_back({{"seriesUid", s.seriesUid},
                                {"volumeId", s.volumeId},
                                {"modality", s.modality},
                                {"description", s.description},
                                {"seriesNumber", s.seriesNumber},
                                {"dims", s.dims},
                                {"files", s.fileCount}});
            std::printf("%s\n", list.dump(2).c_str());
            return 0;
        }
        ingest::IngestProgress progress(progressStyle(build.progress));
        if (*pacsCmd) {
            if (build.output.empty()) throw volume::InputError("pacs needs -o STORE");
            fs::path folder;
            bool temporary = keepFolder.empty();
            if (temporary) {
                char tmpl[] = "/tmp/lightbox-pacs-XXXXXX";
                if (!::mkdtemp(tmpl)) throw std::runtime_error("cannot create a temporary folder");
                folder = tmpl;
            } else {
                folder = keepFolder;
                fs::create_directories(folder);
            }
            struct Cleanup {
                fs::path p;
                bool on;
                ~Cleanup() {
                    std::error_code ec;
                    if (on) fs::remove_all(p, ec);
                }
            } cleanup{folder, temporary};
            pacs::RetrieveOptions ro;
            ro.method = method == "move" ? pacs::RetrieveMethod::Move : pacs::RetrieveMethod::Get;
            ro.storePort = storePort;
            ro.progress = [&](std::size_t d, std::size_t t) {
                if (interrupted) throw Interrupted();
                progress.stage("retrieve", static_cast<std::int64_t>(d), static_cast<std::int64_t>(t));
            };
            std::optional<std::string> ser;
            if (!pacsSeries.empty()) ser = pacsSeries;
            const auto got = pacs::retrieve(ep, study, ser, folder, ro);
            if (got.filesReceived == 0) throw volume::InputError("the PACS sent no instances");
            auto source = dicom::openDicomSeries(folder, {ser, resample});
            const int rc = buildStore(*source, build, progress, t0);
            if (rc == 0) writePatientInfo(folder, source->info().seriesUids, build);
            return rc;
        }
        if (input.empty()) {
            std::fprintf(stderr, "%s", app.help().c_str());
            return 2;
        }
        if (build.output.empty()) throw volume::InputError("give the store to write with -o STORE");
        std::optional<std::string> ser;
        if (!series.empty()) ser = series;
        auto source = openInput(input, ser, resample);
        const int rc = buildStore(*source, build, progress, t0);
        if (rc == 0 && !build.patientInfo.empty()) {
            if (source->info().sourceFormat != "dicom")
                throw volume::InputError("--patient-info applies to DICOM input only");
            writePatientInfo(input, source->info().seriesUids, build);
        }
        return rc;
    } catch (const Interrupted& e) {
        std::fprintf(stderr, "lightbox-ingest: %s\n", e.what());
        return 130;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "lightbox-ingest: error: %s\n", oneLine(e.what()).c_str());
        return 1;
    }
}
