// The files one command-line run writes, handled together so that nothing of the user's is ever
// overwritten and the outputs appear together or not at all.
//
// Every input and output of the run is registered before any work. An output that is the same
// file as an input or as another output (the same path after normalisation, the same file through
// symbolic links, or a hard link: the same st_dev/st_ino) is refused at once, with one line naming
// both paths; --force never changes that. prepare() then refuses an existing output without
// --force, checks that every output's folder exists and takes files, and creates each output's
// temporary file (".slface-tmp-<pid>-<n>-<name>", in the output's own folder, keeping its
// extension: the writers and OpenCV's VideoWriter go by it). The run writes each output to its
// temporary path; commit() checks all of them again and only then moves them into place, each
// with one rename (no-replace unless --force; a failure half-way moves back what was moved). An
// exception before commit, or SIGINT / SIGTERM / SIGHUP at any time before it, removes every
// temporary file: no output appears.
//
// The one output allowed to be an input is the in-place output (merging into a file in place):
// at commit its original is kept as "<file>.bak" (the first free of .bak, .bak.1, .bak.2, ...; an
// older backup is never replaced) and the new file takes its name.
//
// Several OutputSets may be used at once, each from one thread (slface batch: one per video
// being annotated); a signal removes the temporaries of all of them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace slface::cli {

class OutputSet {
public:
    /// `force`: an existing file at an output path (an earlier run's output) may be replaced.
    explicit OutputSet(bool force);
    /// Removes the temporary files when commit() did not run; restores the signal handlers.
    ~OutputSet();
    OutputSet(const OutputSet&) = delete;
    OutputSet& operator=(const OutputSet&) = delete;

    /// A file the run reads; `role` names it in messages ("the video", "the --truth file").
    /// Throws Error(invalid_argument) when an output registered before is the same file.
    void add_input(const std::string& path, const std::string& role);
    /// Every regular file directly in `folder` (e.g. the models), as add_input. A missing
    /// folder adds nothing.
    void add_input_folder(const std::string& folder, const std::string& role);

    /// A file the run writes; returns its handle for temporary_path(), write() and path().
    /// Throws Error(invalid_argument) when it is the same file as an input or another output.
    std::size_t add_output(const std::string& path, const std::string& role);
    /// The output that replaces the input `input` in place (same path after normalisation
    /// and symbolic links; a hard link elsewhere is refused as add_output refuses it). At commit
    /// the original is kept as a backup, with or without --force.
    std::size_t add_in_place_output(const std::string& path, const std::string& role, const std::string& input);

    /// Before the work: refuses an existing output without --force (Error(exists)) and an output
    /// that is a folder; refuses a missing or unwritable folder (Error(io)) by creating every
    /// temporary file now; installs the handlers that remove them on SIGINT, SIGTERM, SIGHUP.
    void prepare();

    /// The path the output's writer writes to (after prepare(); the file exists, empty).
    const std::string& temporary_path(std::size_t output) const;
    /// The output's path as given.
    const std::string& path(std::size_t output) const;
    /// How many outputs are registered (handles 0 .. output_count() - 1, in registration order).
    std::size_t output_count() const { return outputs_.size(); }

    using Writer = std::function<void(const std::string& temporary_path)>;
    /// Runs `writer` on the output's temporary path (the writer replaces the empty file there).
    /// For quick writers that are atomic themselves (a temporary of their own, then a rename):
    /// a signal that arrives meanwhile is acted on when the writer returns, so that no file
    /// of the writer is left behind. An Error from the writer is rethrown naming path(output)
    /// instead of the temporary path.
    void write(std::size_t output, const Writer& writer);
    /// As write(), for a long writer that must stay interruptible: a signal meanwhile removes
    /// `writer_scratch` (the file the writer makes on the way to the temporary path) along with
    /// the temporaries at once.
    void write_interruptible(std::size_t output, const std::string& writer_scratch, const Writer& writer);

    /// Checks every output again (identities, no-replace unless --force), keeps the in-place
    /// output's original as a backup, then moves every temporary file into place. On a failure
    /// what was moved is moved back (a replaced file is swapped back where the file system can
    /// swap names, renameat2(RENAME_EXCHANGE)), the temporaries are removed and the backup is
    /// taken away again. Signals are held until it is done.
    void commit();

    /// After commit(): where the in-place output's original was kept ("" for other outputs).
    const std::string& backup_path(std::size_t output) const;

private:
    // A path and what it is now on disk: the device and inode of an existing file (through
    // symbolic links), and the canonical path (the parent's canonical path + the name for a
    // file that does not exist yet).
    struct Entry {
        std::string path, role, canonical;
        bool exists = false;
        unsigned long long dev = 0, ino = 0;
    };
    struct Output {
        Entry entry;
        std::string target;     // where commit() puts it (the real file of an in-place output)
        std::string temporary;  // after prepare()
        std::string backup;     // after commit(), the in-place output's original
        std::string scratch;    // a long writer's own temporary (write_interruptible)
        bool in_place = false;
        std::size_t input = 0;  // the input an in-place output replaces
        int slot = -1, scratch_slot = -1;  // in the signal handler's list
    };
    void check_against_all(const Entry& e, bool is_output, std::size_t skip_input) const;
    void check_outputs_again();
    Entry make_entry(const std::string& path, const std::string& role) const;

    bool force_;
    bool prepared_ = false;
    bool committed_ = false;
    std::vector<Entry> inputs_;
    std::vector<Output> outputs_;
};

}  // namespace slface::cli
