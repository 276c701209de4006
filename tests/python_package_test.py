#!/usr/bin/env python3
"""The slface package (python/) on real data, as installed into a venv by tests/python_venv.py:
numpy in with any strides, numpy out, the exception classes, the four components against the
full pipeline, streaming against analyze_video, annotate and write_eaf, the PNM reader and the
examples. unittest, stdlib and numpy only.

Environment (set by tests/CMakeLists.txt):
  SLFACE_C_LIBRARY          the libslface_c to load
  SLFACE_MEDIA_DIR          the sample media (photos, cap13_edit2.mp4)
  SLFACE_TEST_SCRATCH       a folder for outputs (this test's subfolder is removed at the end)
  SLFACE_TEST_TO_PPM        tests/tools/to_ppm.cpp (photos -> PPM)
  SLFACE_TEST_VIDEO_FRAMES  tests/tools/video_frames.cpp (a video's decoded frames as PPM)
  SLFACE_EXAMPLES_DIR       examples/python
  SLFACE_SHARED_DIR         ../shared (the ELAN sample file; the merge test is skipped without it)
"""

import os
import shutil
import subprocess
import sys
import unittest
from xml.etree import ElementTree

import numpy as np

sys.dont_write_bytecode = True
import slface  # noqa: E402

SCRATCH_ROOT = os.environ.get("SLFACE_TEST_SCRATCH") or os.path.join(os.getcwd(), "scratch")
SCRATCH = os.path.join(SCRATCH_ROOT, "python_package")
MEDIA = os.environ.get("SLFACE_MEDIA_DIR", "")
TO_PPM = os.environ.get("SLFACE_TEST_TO_PPM", "")
VIDEO_FRAMES = os.environ.get("SLFACE_TEST_VIDEO_FRAMES", "")
EXAMPLES = os.environ.get("SLFACE_EXAMPLES_DIR", "")
SHARED = os.environ.get("SLFACE_SHARED_DIR", "")
PHOTOS = ("franck_01829.jpg", "audrey.jpg", "cage.jpg", "obama4_crop.jpg", "joconde.jpg")
VIDEO = "cap13_edit2.mp4"


def require(path, what):
    if not path or not os.path.exists(path):
        raise AssertionError("%s missing: %r (run through ctest)" % (what, path))
    return path


def photo(name):
    """A sample photo as an RGB numpy array (converted to PPM by slface_to_ppm once)."""
    ppm = os.path.join(SCRATCH, os.path.splitext(name)[0] + ".ppm")
    if not os.path.exists(ppm):
        subprocess.run([require(TO_PPM, "slface_to_ppm"), require(os.path.join(MEDIA, name), "photo"), ppm],
                       check=True, stderr=subprocess.DEVNULL)
    return slface.read_pnm(ppm)


def near_covered(track, reach):
    """Frames within `reach` frames of one where the track saw a region covered. There the
    pipeline's states may differ from StateClassifier.classify(track.features): with one eye
    covered the pipeline classifies the eyes from the other eye's openness, and the median filter
    carries that `reach` frames (its half window) on."""
    covered = np.any(track.visibility < slface.COVERED_BELOW, axis=1)
    near = covered.copy()
    for k in range(1, reach + 1):
        near[k:] |= covered[:-k]
        near[:-k] |= covered[k:]
    return near


def assert_states_equal_away_from_cover(test, got, track, reach):
    """got (States) is track.states wherever no covered region is within `reach` frames."""
    away = ~near_covered(track, reach)
    np.testing.assert_array_equal(got.codes[away], track.states.codes[away])
    np.testing.assert_array_equal(got.confidence[away], track.states.confidence[away])
    differ = np.any(got.codes != track.states.codes, axis=1)
    test.assertFalse(np.any(differ & away), "the states differ only near a covered region")


def video_frames(path, max_frames=0):
    """(RGB frame, index, time_ms) of every frame of a video, as slface's video reader decodes it."""
    command = [require(VIDEO_FRAMES, "slface_video_frames"), path] + ([str(max_frames)] if max_frames else [])
    with subprocess.Popen(command, stdout=subprocess.PIPE) as proc:
        for image, comments in slface.read_pnm_stream(proc.stdout, path):
            yield image, int(comments["index"]), float(comments["time_ms"])
    if proc.returncode != 0:
        raise AssertionError("%s failed (%d)" % (command, proc.returncode))


class Base(unittest.TestCase):
    analyzer = None

    @classmethod
    def setUpClass(cls):
        os.makedirs(SCRATCH, exist_ok=True)
        if Base.analyzer is None:
            Base.analyzer = slface.Analyzer()

    def assertSameFaces(self, a, b):
        self.assertEqual(len(a), len(b))
        for name in ("boxes", "scores", "pose", "shape", "base", "extended"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


class PackageTest(Base):
    def test_loaded_from_the_environment(self):
        self.assertEqual(slface.library_path(), os.environ["SLFACE_C_LIBRARY"])
        self.assertRegex(slface.version(), r"^\d+\.\d+\.\d+$")
        here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        self.assertFalse(os.path.abspath(slface.__file__).startswith(os.path.join(here, "python")),
                         "the installed package, not the source tree's")

    def test_found_through_the_loader_by_soname(self):
        env = dict(os.environ, LD_LIBRARY_PATH=os.path.dirname(os.environ["SLFACE_C_LIBRARY"]))
        del env["SLFACE_C_LIBRARY"]
        done = subprocess.run([sys.executable, "-c", "import slface; print(slface.library_path(), slface.version())"],
                              env=env, capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertEqual(done.stdout.split(), ["libslface_c.so.0", slface.version()])

    def test_missing_library_is_a_clear_import_error(self):
        env = dict(os.environ, SLFACE_C_LIBRARY=os.path.join(SCRATCH, "no_such_libslface_c.so"))
        done = subprocess.run([sys.executable, "-c", "import slface"], env=env, capture_output=True, text=True)
        self.assertNotEqual(done.returncode, 0)
        self.assertIn("LibraryNotFoundError: SLFACE_C_LIBRARY=%s does not exist" % env["SLFACE_C_LIBRARY"],
                      done.stderr)


class ErrorTest(Base):
    def test_classes_carry_the_status_and_message(self):
        missing = os.path.join(SCRATCH, "no_such_video.mp4")
        with self.assertRaises(slface.IoError) as caught:
            self.analyzer.analyze_video(missing)
        e = caught.exception
        self.assertIsInstance(e, slface.Error)
        self.assertEqual((e.code, e.name), (slface.E_IO, "SLFACE_E_IO"))
        self.assertIn("no_such_video.mp4", e.message)
        self.assertEqual(str(e), "%s (SLFACE_E_IO)" % e.message)
        self.assertEqual(e.message, slface.last_error())

    def test_each_status_has_its_class(self):
        for cls, code in ((slface.InvalidArgumentError, -1), (slface.IoError, -2), (slface.DecodeError, -3),
                          (slface.ModelError, -4), (slface.ExistsError, -5), (slface.CancelledError, -6),
                          (slface.VersionError, -7), (slface.NoMemoryError, -8), (slface.InternalError, -99)):
            e = slface.errors.error_for(code, slface.status_name(code), "m")
            self.assertIs(type(e), cls)
            self.assertEqual(e.code, code)
            self.assertEqual(e.name, slface.status_name(code))
        self.assertIs(type(slface.errors.error_for(-50, "SLFACE_E_UNKNOWN", "m")), slface.Error)
        self.assertTrue(issubclass(slface.InvalidArgumentError, ValueError))
        self.assertTrue(issubclass(slface.NoMemoryError, MemoryError))

    def test_library_refusals(self):
        with self.assertRaises(slface.InvalidArgumentError) as caught:
            slface.Analyzer(pose_method="no-such-method")
        self.assertIn("no-such-method", caught.exception.message)
        with self.assertRaises(slface.ModelError):
            slface.Analyzer(shape_predictor_path=os.path.join(SCRATCH, "missing_sp68.dat"))
        text = os.path.join(SCRATCH, "text.mp4")
        with open(text, "w") as f:
            f.write("not a video\n")
        with self.assertRaises(slface.DecodeError):
            self.analyzer.analyze_video(text)
        huge = np.lib.stride_tricks.as_strided(np.zeros(1, np.uint8), shape=(9000, 9000), strides=(0, 0))
        with self.assertRaises(slface.InvalidArgumentError) as caught:
            self.analyzer.analyze_image(huge)  # copied to contiguous (81 MB), then refused by the library
        self.assertIn("the limit is 64 megapixels", caught.exception.message)


class ImageInputTest(Base):
    """numpy images: checked with messages naming the problem; any strides give the same result."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.rgb = photo("franck_01829.jpg")
        cls.faces = cls.analyzer.analyze_image(cls.rgb)

    def refused(self, error, image, format=None, mentions=()):
        with self.assertRaises(error) as caught:
            self.analyzer.analyze_image(image, format)
        self.assertNotIsInstance(caught.exception, slface.Error, "checked before the C call")
        for text in mentions:
            self.assertIn(text, str(caught.exception))

    def test_bad_images(self):
        self.refused(TypeError, self.rgb.tolist(), mentions=("numpy.ndarray", "list"))
        self.refused(TypeError, self.rgb.tobytes(), mentions=("numpy.ndarray", "bytes"))
        self.refused(TypeError, self.rgb.astype(np.float32), mentions=("dtype float32", "uint8"))
        self.refused(TypeError, self.rgb.astype(np.uint16), mentions=("dtype uint16",))
        self.refused(ValueError, self.rgb[:, :, :2], mentions=("2 channels", "shape (%d, %d, 2)" % self.rgb.shape[:2]))
        self.refused(ValueError, self.rgb[None], mentions=("4 dimensions",))
        self.refused(ValueError, self.rgb[0, :, 0], mentions=("1 dimension",))
        self.refused(ValueError, self.rgb[:0], mentions=("no pixels", "(0, %d, 3)" % self.rgb.shape[1]))
        self.refused(ValueError, self.rgb, "rgba", mentions=("'rgba' has 4 channels; the image has 3",))
        self.refused(ValueError, self.rgb[:, :, 0], "bgr", mentions=("'bgr' has 3 channels; the image has 1",))
        self.refused(ValueError, self.rgb, "hsv", mentions=("unknown pixel format 'hsv'",))
        self.refused(ValueError, self.rgb, 42, mentions=("unknown pixel format 42",))
        self.refused(ValueError, self.rgb, True, mentions=("unknown pixel format True",))

    def test_found_on_real_photos(self):
        for name in PHOTOS:
            with self.subTest(photo=name):
                image = photo(name)
                faces = self.analyzer.analyze_image(image)
                self.assertGreaterEqual(len(faces), 1, name)
                self.assertEqual(faces.pose.shape, (len(faces), 3))
                self.assertEqual(faces.extended.shape, (len(faces), 22, 2))
                self.assertEqual(faces.shape.dtype, np.float32)
                x, y, w, h = faces.boxes[0]
                inside = (faces.extended[0] >= (x - w / 2, y - h / 2)) & (faces.extended[0] <= (x + 1.5 * w, y + 1.5 * h))
                self.assertTrue(inside.all(), "the 22 points are around the face box")

    def test_strided_views_give_the_contiguous_result(self):
        rgb = self.rgb
        h, w = rgb.shape[:2]
        padded = np.zeros((h + 20, w + 30, 3), np.uint8)
        padded[7:7 + h, 11:11 + w] = rgb
        crop = padded[7:7 + h, 11:11 + w]                      # rows further apart: passed as is
        flipped = np.ascontiguousarray(rgb[::-1])[::-1]        # negative row stride: copied
        mirrored = np.ascontiguousarray(rgb[:, ::-1])[:, ::-1]  # negative column stride
        wide = np.zeros((h, w * 2, 3), np.uint8)
        wide[:, ::2] = rgb
        every_other = wide[:, ::2]                             # a column step
        fortran = np.asfortranarray(rgb)                       # channel planes
        transposed = np.ascontiguousarray(rgb.transpose(1, 0, 2)).transpose(1, 0, 2)
        self.assertFalse(crop.flags.c_contiguous)
        for name, view in (("crop", crop), ("flipped", flipped), ("mirrored", mirrored),
                           ("column step", every_other), ("fortran", fortran), ("transposed", transposed)):
            with self.subTest(view=name):
                np.testing.assert_array_equal(view, rgb)
                self.assertSameFaces(self.analyzer.analyze_image(view), self.faces)

    def test_channel_orders_and_grey_agree(self):
        self.assertSameFaces(self.analyzer.analyze_image(self.rgb[:, :, ::-1], "bgr"), self.faces)
        alpha = np.full(self.rgb.shape[:2] + (1,), 255, np.uint8)
        self.assertSameFaces(self.analyzer.analyze_image(np.concatenate([self.rgb, alpha], axis=2)), self.faces)
        self.assertSameFaces(self.analyzer.analyze_image(np.concatenate([self.rgb[:, :, ::-1], alpha], axis=2),
                                                         slface.PIXEL_BGRA32), self.faces)
        grey = np.ascontiguousarray(self.rgb[:, :, 1])
        self.assertSameFaces(self.analyzer.analyze_image(grey[:, :, None]), self.analyzer.analyze_image(grey))
        self.assertSameFaces(self.analyzer.analyze_image(self.rgb[:, :, 1]), self.analyzer.analyze_image(grey))

    def test_readonly_input_is_not_written(self):
        image = self.rgb.copy()
        image.flags.writeable = False
        before = image.copy()
        self.assertSameFaces(self.analyzer.analyze_image(image), self.faces)
        np.testing.assert_array_equal(image, before)


class PnmTest(Base):
    def test_round_trip_and_stream(self):
        rgb = photo("audrey.jpg")
        path = os.path.join(SCRATCH, "round.ppm")
        slface.write_pnm(path, rgb[::2, ::3])
        np.testing.assert_array_equal(slface.read_pnm(path), rgb[::2, ::3])
        grey = os.path.join(SCRATCH, "round.pgm")
        slface.write_pnm(grey, rgb[:, :, 0])
        np.testing.assert_array_equal(slface.read_pnm(grey), rgb[:, :, 0])
        with open(path, "ab") as out, open(grey, "rb") as second:
            out.write(second.read())
        with open(path, "rb") as f:
            images = [image for image, _ in slface.read_pnm_stream(f, path)]
        self.assertEqual([i.shape for i in images], [rgb[::2, ::3].shape, rgb.shape[:2]])

    def test_bad_files(self):
        cases = {"png": b"\x89PNG\r\n\x1a\n", "ascii": b"P3\n2 2\n255\n", "16bit": b"P6\n2 2\n65535\n" + bytes(24),
                 "short": b"P6\n4 4\n255\n" + bytes(10), "header": b"P6\n4", "empty": b""}
        for name, data in cases.items():
            with self.subTest(case=name):
                path = os.path.join(SCRATCH, "bad_%s.ppm" % name)
                with open(path, "wb") as f:
                    f.write(data)
                with self.assertRaises(ValueError) as caught:
                    slface.read_pnm(path)
                self.assertIn(path, str(caught.exception))


class VideoTest(Base):
    """cap13_edit2.mp4: the track as arrays, annotate and write_eaf."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.video = require(os.path.join(MEDIA, VIDEO), "sample video")
        cls.track = cls.analyzer.analyze_video(cls.video)

    @classmethod
    def tearDownClass(cls):
        cls.track.close()

    def test_track_arrays(self):
        t = self.track
        n = len(t)
        self.assertEqual(n, t.decode.frames_decoded)
        self.assertEqual((t.video.width, t.video.height), (400, 300))
        self.assertEqual(t.pose.shape, (n, 3))
        self.assertEqual(t.smoothed.shape, (n, 3))
        self.assertEqual(t.states.codes.shape, (n, 4))
        self.assertGreater(t.faces_found, n * 0.9)
        face = t.has_face
        self.assertTrue(np.all(np.isfinite(t.pose[face])) and np.all(np.isnan(t.pose[~face])))
        self.assertLess(np.abs(np.diff(t.smoothed[face][:, 0])).mean(), np.abs(np.diff(t.pose[face][:, 0])).mean(),
                        "the smoothed yaw moves less from frame to frame")

    def test_frames_tool_decodes_what_the_pipeline_sees(self):
        times = [time_ms for _, _, time_ms in video_frames(self.video)]
        np.testing.assert_array_equal(np.array(times), self.track.time_ms)

    def test_annotate_writes_the_eaf(self):
        eaf = os.path.join(SCRATCH, "cap13.eaf")
        with slface.annotate(self.video, eaf, analyzer=self.analyzer) as track:
            np.testing.assert_array_equal(track.pose, self.track.pose)
        with open(eaf, encoding="utf-8") as f:
            text = f.read()
        for tier in ("HeadYaw", "HeadMovement", "Eyes", "Blink"):
            self.assertIn('TIER_ID="%s"' % tier, text)
        self.assertIn(VIDEO, text)
        listing = sorted(os.listdir(SCRATCH))
        with self.assertRaises(slface.ExistsError):
            slface.annotate(self.video, eaf, analyzer=self.analyzer)
        self.assertEqual(sorted(os.listdir(SCRATCH)), listing, "nothing left behind")
        self.track.write_eaf(eaf, overwrite=True)

    def test_confidence_arrays(self):
        """face_source, pose_confidence and visibility per frame, the occlusions: as the C ABI
        gives them, consistent with has_face, and what write_eaf's time series and Occlusion tier
        hold (a different path through the library)."""
        t = self.track
        n = len(t)
        self.assertEqual((t.face_source.shape, t.face_source.dtype), ((n,), np.int32))
        self.assertEqual((t.pose_confidence.shape, t.pose_confidence.dtype), ((n,), np.float64))
        self.assertEqual((t.visibility.shape, t.visibility.dtype), ((n, 6), np.float32))
        self.assertFalse(t.visibility.flags.writeable)
        self.assertEqual(slface.REGIONS, ("mouth", "left_eye", "right_eye", "left_brow", "right_brow", "face"))
        np.testing.assert_array_equal(t.face_source != slface.FACE_SOURCE_NONE, t.has_face)
        self.assertTrue(set(np.unique(t.face_source)) <= set(range(len(slface.FACE_SOURCES))))
        self.assertTrue(np.all((t.pose_confidence >= 0) & (t.pose_confidence <= 1)))
        self.assertTrue(np.all(t.pose_confidence[~t.has_face] == 0))
        seen = ~np.isnan(t.visibility[:, 0])
        np.testing.assert_array_equal(np.isnan(t.visibility), np.repeat(~seen[:, None], 6, axis=1))
        self.assertTrue(np.all(t.has_face[seen]), "a visibility only with a face")
        self.assertGreater(seen.sum(), n * 0.8)
        self.assertTrue(np.all((t.visibility[seen] >= 0) & (t.visibility[seen] <= 1)))

        vocabulary = slface.occlusion_vocabulary()
        self.assertEqual(len(vocabulary), 32)
        self.assertEqual(vocabulary[0], "face")
        occlusions = t.occlusions
        self.assertIsInstance(occlusions, list)
        covered = np.any(t.visibility[seen] < slface.COVERED_BELOW, axis=1)
        inside = np.zeros(n, bool)
        for s in occlusions:
            self.assertIsInstance(s, slface.Segment)
            self.assertIn(s.value, vocabulary)
            self.assertLess(s.start_ms, s.end_ms)
            inside |= (t.time_ms >= s.start_ms) & (t.time_ms < s.end_ms)
        np.testing.assert_array_equal(inside[seen], covered, "the segments cover exactly the frames with a covered region")
        self.assertFalse(np.any(inside[~seen]))

        # The same numbers through write_eaf: the time-series CSV (3 decimals, NaN where none)
        # and the Occlusion tier.
        folder = os.path.join(SCRATCH, "confidence")
        os.makedirs(folder, exist_ok=True)
        eaf = os.path.join(folder, "cap13.eaf")
        t.write_eaf(eaf, overwrite=True)
        with open(os.path.join(folder, "cap13_timeseries.csv"), encoding="utf-8") as f:
            header = f.readline().lstrip("# ").strip().split(",")
            rows = np.array([[float(v) for v in line.split(",")] for line in f])
        self.assertEqual(len(rows), n)
        columns = ["pose_confidence"] + ["vis_" + r for r in slface.REGIONS]
        got = rows[:, [header.index(c) for c in columns]]
        expected = np.column_stack([np.where(t.has_face, t.pose_confidence, np.nan), t.visibility.astype(np.float64)])
        np.testing.assert_allclose(got, expected, atol=0.0005 + 1e-9)
        np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
        root = ElementTree.parse(eaf).getroot()
        slots = {ts.get("TIME_SLOT_ID"): int(ts.get("TIME_VALUE")) for ts in root.iter("TIME_SLOT")}
        tier = [tr for tr in root.iter("TIER") if tr.get("TIER_ID") == "Occlusion"]
        self.assertEqual(len(tier), 1)
        annotations = [(slots[a.get("TIME_SLOT_REF1")], slots[a.get("TIME_SLOT_REF2")], a.findtext("ANNOTATION_VALUE"))
                       for a in tier[0].iter("ALIGNABLE_ANNOTATION")]
        self.assertEqual(annotations, [(round(s.start_ms), round(s.end_ms), s.value) for s in occlusions])

    def test_cancel_and_bad_options(self):
        with self.assertRaises(slface.CancelledError):
            self.analyzer.analyze_video(self.video, lambda done, total: done >= 20)
        with self.assertRaises(TypeError) as caught:
            self.track.write_eaf(12)
        self.assertIn("path must be a str, bytes or os.PathLike, not int", str(caught.exception))

def tier_counts(eaf):
    """{tier id: number of annotations} of an .eaf."""
    import xml.etree.ElementTree as ET
    return {tier.get("TIER_ID"): len(tier.findall("ANNOTATION")) for tier in ET.parse(eaf).getroot().iter("TIER")}


def clip():
    """The first 120 frames of cap13_edit2.mp4 as a video file (made by slface_to_ppm once)."""
    path = os.path.join(SCRATCH, "clip.mp4")
    if not os.path.exists(path):
        subprocess.run([require(TO_PPM, "slface_to_ppm"), "--clip", os.path.join(MEDIA, VIDEO), path, "120"],
                       check=True, stderr=subprocess.DEVNULL)
    return path


class AnalyzerOptionsTest(Base):
    """The analyzer's options of C ABI 0.2 reach the pipeline."""

    def test_median_window_is_the_classifiers(self):
        with slface.Analyzer(median_window=1) as analyzer, analyzer.analyze_video(clip()) as t, \
                slface.StateClassifier() as classifier:
            expected = classifier.classify(t.features, t.has_face, median_window=1)
            assert_states_equal_away_from_cover(self, expected, t, 0)

    def test_no_states_and_no_smoothing(self):
        with slface.Analyzer(state_models="none", smoothing=False) as analyzer, analyzer.analyze_video(clip()) as t:
            self.assertTrue(np.all(t.states.codes == -1))
            self.assertEqual(t.states.labels, ((), (), (), ()))
            self.assertTrue(t.has_face.any())
            np.testing.assert_array_equal(t.smoothed, t.pose)

    def test_refusals(self):
        with self.assertRaises(slface.IoError):
            slface.Analyzer(state_models=os.path.join(SCRATCH, "no_states.txt"))
        for option in (dict(smoothing_cutoff=0.7), dict(median_window=4), dict(landmark_method="mediapipe"),
                       dict(min_duration_ms=-1), dict(hysteresis_deg=-1), dict(min_swings=0),
                       dict(min_blink_ms=600, max_blink_ms=500)):
            with self.subTest(option=option), self.assertRaises(slface.InvalidArgumentError):
                slface.Analyzer(**option)
        with self.assertRaises(TypeError) as caught:
            slface.Analyzer(yaw_threshold=5)
        self.assertIn("unknown option 'yaw_threshold'", str(caught.exception))
        with self.assertRaises(TypeError):
            slface.Analyzer(version=3)

    def test_options_of_0_3(self):
        """detect_occlusion=False: every region of every frame with a visibility seen, no
        occlusion; max_frames stops the video; threads and the spill settings are taken."""
        with slface.Analyzer(detect_occlusion=False, threads=1, max_frames=30, spill_after_frames=8,
                             spill_dir=SCRATCH) as analyzer, analyzer.analyze_video(clip()) as t:
            self.assertEqual(len(t.has_face), 30)
            seen = ~np.isnan(t.visibility[:, 0])
            self.assertGreater(int(seen.sum()), 15)
            np.testing.assert_array_equal(t.visibility[seen], np.ones((int(seen.sum()), 6), np.float32))
            self.assertEqual(t.occlusions, [])
        for option in (dict(detect_occlusion=2), dict(threads=-1), dict(max_frames=-1), dict(spill_after_frames=-2)):
            with self.subTest(option=option), self.assertRaises(slface.InvalidArgumentError) as caught:
                slface.Analyzer(**option)
            self.assertIn(next(iter(option)), str(caught.exception))

    def test_analysis_options_reach_the_eaf(self):
        """Non-default direction and head-movement options of the Analyzer change the tiers the
        EAF maps from the track; the states do not depend on them."""
        counts = {}
        custom = dict(roll_threshold_deg=1, hysteresis_deg=0, min_duration_ms=40, nod_swing_deg=1, shake_swing_deg=1,
                      min_swings=1)
        for name, options in (("default", {}), ("custom", custom)):
            eaf = os.path.join(SCRATCH, "options_%s.eaf" % name)
            with slface.annotate(clip(), eaf, overwrite=True, time_series=False, **options):
                pass
            counts[name] = tier_counts(eaf)
        for tier in ("HeadRoll", "HeadMovement"):  # the clip's roll crosses 0 within +-1.5 degrees
            self.assertGreater(counts["custom"][tier], counts["default"][tier], tier)
        self.assertEqual(counts["default"]["Eyes"], counts["custom"]["Eyes"], "the states do not depend on them")


def cap13_stills(count=4, step=150):
    """`count` frames of cap13_edit2.mp4, `step` apart, as RGB arrays."""
    frames = []
    for image, index, _ in video_frames(os.path.join(MEDIA, VIDEO), count * step):
        if index % step == 0:
            frames.append(image.copy())
    return frames


class ComponentsTest(Base):
    """Each component alone gives the full pipeline's numbers for the same input: on photos and on
    cap13_edit2 frames, analyze_image's pose and 22 points; on the whole video, the track's
    features and states."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.images = [photo(name) for name in PHOTOS] + cap13_stills()
        cls.results = [cls.analyzer.analyze_image(image) for image in cls.images]
        cls.track = cls.analyzer.analyze_video(require(os.path.join(MEDIA, VIDEO), "sample video"))

    @classmethod
    def tearDownClass(cls):
        cls.track.close()

    def each_face(self):
        for image, faces in zip(self.images, self.results):
            self.assertGreaterEqual(len(faces), 1)
            for i in range(len(faces)):
                yield image, faces, i

    def test_head_pose_pnp_equals_the_pipeline(self):
        with slface.HeadPose() as pose:
            self.assertEqual(pose.method, "pnp")
            for image, faces, i in self.each_face():
                np.testing.assert_array_equal(pose.estimate(image, faces.shape[i], faces.boxes[i]), faces.pose[i])
                # Any strides for the pixels and the points.
                np.testing.assert_array_equal(pose.estimate(image[:, :, ::-1], faces.shape[i][::-1][::-1],
                                                            faces.boxes[i], "bgr"), faces.pose[i])

    def test_head_pose_svr_equals_the_svr_pipeline(self):
        with slface.Analyzer(pose_method="svr") as analyzer, slface.HeadPose("svr") as pose:
            self.assertEqual(pose.method, "svr")
            for image in self.images[:3] + self.images[-2:]:
                faces = analyzer.analyze_image(image)
                for i in range(len(faces)):
                    np.testing.assert_array_equal(pose.estimate(image, faces.shape[i], faces.boxes[i]), faces.pose[i])

    def test_head_pose_refusals(self):
        with self.assertRaises(slface.InvalidArgumentError) as caught:
            slface.HeadPose("euler")
        self.assertIn("unknown head-pose method 'euler'", caught.exception.message)
        with self.assertRaises(slface.ModelError):
            slface.HeadPose("pnp", model_path=os.path.join(SCRATCH, "no_mean_face.txt"))
        image, faces = self.images[0], self.results[0]
        with slface.HeadPose() as pose:
            for bad, error, text in ((faces.shape[0][:67], ValueError, "shape must have shape (68, 2)"),
                                     ("points", TypeError, "shape must be a 68 x 2 array"),
                                     (np.full((68, 2), np.nan), ValueError, "NaN")):
                with self.assertRaises(error) as caught:
                    pose.estimate(image, bad)
                self.assertIn(text, str(caught.exception))
            with self.assertRaises(ValueError) as caught:
                pose.estimate(image, faces.shape[0], box=(1, 2, 3))
            self.assertIn("box must be (x, y, width, height)", str(caught.exception))
        with self.assertRaises(ValueError) as caught:
            pose.estimate(image, faces.shape[0])
        self.assertIn("head-pose estimator is closed", str(caught.exception))

    def test_landmark_ensemble_equals_the_pipeline(self):
        with slface.LandmarkEnsemble() as ensemble:
            self.assertEqual(ensemble.method, "ensemble")
            for image, faces, i in self.each_face():
                got = ensemble.locate(image, faces.shape[i])
                np.testing.assert_array_equal(got.points, faces.extended[i])
                self.assertEqual(got.sources.shape, (22,))
                self.assertTrue(set(got.source_names) <= {"dlib", "lem"})

    def test_landmark_methods_equal_the_pipeline_with_that_method(self):
        for method in ("lem", "dlib"):
            with self.subTest(method=method), slface.Analyzer(landmark_method=method) as analyzer, \
                    slface.LandmarkEnsemble(method) as ensemble:
                for image in self.images:
                    faces = analyzer.analyze_image(image)
                    for i in range(len(faces)):
                        got = ensemble.locate(image, faces.shape[i])
                        np.testing.assert_array_equal(got.points, faces.extended[i])
                        if method == "dlib":
                            self.assertEqual(set(got.source_names), {"dlib"})
        with self.assertRaises(slface.InvalidArgumentError):
            slface.LandmarkEnsemble("mediapipe")

    def test_lem_places_points_on_real_faces(self):
        with slface.LandmarkEnsemble("lem") as ensemble:
            sources = np.concatenate([ensemble.locate(image, faces.shape[i]).sources
                                      for image, faces, i in self.each_face()])
        self.assertTrue(np.any(sources == slface.SOURCE_LEM), "LEM measured some group on %d faces" % len(sources))

    def test_facial_features_equal_the_tracks(self):
        t = self.track
        features = slface.FacialFeatures()
        self.assertEqual(features.names, t.feature_names)
        self.assertEqual(len(features.names), t.features.shape[1])
        face = np.flatnonzero(t.has_face)
        batch = features.compute(t.extended[face], t.shape[face])
        # The track's features are the component's, but in frames where it saw a region covered
        # (its features unmeasured; a covered eye's openness taken from the other eye).
        covered = np.any(t.visibility[face] < slface.COVERED_BELOW, axis=1)
        np.testing.assert_array_equal(batch[~covered], t.features[face][~covered])
        differs = np.any(~((batch == t.features[face]) | (np.isnan(batch) & np.isnan(t.features[face]))), axis=1)
        self.assertTrue(np.all(covered[differs]), "features differ only where a region is covered")
        for i in face[:50][~covered[:50]]:
            np.testing.assert_array_equal(features(t.extended[i], t.shape[i]), t.features[i])
        self.assertTrue(np.all(np.isnan(t.features[~t.has_face])))
        mi = features.names.index("Mi")
        self.assertTrue(np.isnan(features(t.extended[face[0]])[mi]), "the inner-lip gap needs the 68 points")
        with self.assertRaises(ValueError) as caught:
            features(t.extended[face[0]][:21])
        self.assertIn("extended must have shape (22, 2)", str(caught.exception))

    def test_components_on_the_tracks_frames(self):
        """HeadPose and LandmarkEnsemble on cap13_edit2's frames with the track's 68 points and
        boxes give the track's unfiltered pose and 22 points."""
        t = self.track
        self.assertTrue(np.all(np.isfinite(t.shape[t.has_face])))
        with slface.HeadPose() as pose, slface.LandmarkEnsemble() as ensemble:
            checked = 0
            for image, index, _ in video_frames(os.path.join(MEDIA, VIDEO), 200):
                if index % 10 or not t.has_face[index]:
                    continue
                np.testing.assert_array_equal(pose.estimate(image, t.shape[index], t.boxes[index]), t.pose[index])
                located = ensemble.locate(image, t.shape[index])
                np.testing.assert_array_equal(located.points, t.extended[index])
                np.testing.assert_array_equal(located.sources, t.sources[index])
                checked += 1
        self.assertGreaterEqual(checked, 15)

    def test_state_classifier_equals_the_tracks_states(self):
        t = self.track
        with slface.StateClassifier() as classifier:
            self.assertEqual(classifier.labels, t.states.labels)
            self.assertTrue(all(classifier.has_element(e) for e in slface.ELEMENTS))
            got = classifier.classify(t.features, t.has_face)
            assert_states_equal_away_from_cover(self, got, t, 2)
            away = ~near_covered(t, 2)
            self.assertEqual(list(got.names("eye")[away]), list(t.states.names("eye")[away]))
            # Any layout of the feature matrix: a row stride is passed, other layouts copied.
            wide = np.full((len(t), t.features.shape[1] + 5), 7.0)
            wide[:, 2:2 + t.features.shape[1]] = t.features
            for name, view in (("wider rows", wide[:, 2:2 + t.features.shape[1]]),
                               ("fortran", np.asfortranarray(t.features)),
                               ("reversed twice", t.features[::-1][::-1])):
                with self.subTest(layout=name):
                    np.testing.assert_array_equal(classifier.classify(view, t.has_face).codes, got.codes)
            unfiltered = classifier.classify(t.features, t.has_face, median_window=1)
            self.assertFalse(np.array_equal(unfiltered.codes, got.codes), "the median filter changes some frames")
            self.assertEqual(len(classifier.classify(np.zeros((0, 19)))), 0)

    def test_state_classifier_refusals(self):
        with self.assertRaises(slface.IoError):
            slface.StateClassifier(os.path.join(SCRATCH, "no_states.txt"))
        bad = os.path.join(SCRATCH, "bad_states.txt")
        with open(bad, "w") as f:
            f.write("not a states file\n")
        with self.assertRaises(slface.ModelError):
            slface.StateClassifier(bad)
        t = self.track
        with slface.StateClassifier() as classifier:
            for args, error, text in (((t.features[:, 0],), ValueError, "2-D"),
                                      ((np.zeros((3, 40)),), ValueError, "40 columns"),
                                      ((t.features, t.has_face[:-1]), ValueError, "one value per frame")):
                with self.assertRaises(error) as caught:
                    classifier.classify(*args)
                self.assertIn(text, str(caught.exception))
            with self.assertRaises(slface.InvalidArgumentError) as caught:
                classifier.classify(t.features, median_window=4)
            self.assertIn("median", caught.exception.message)


class StreamTest(Base):
    """cap13_edit2.mp4's frames pushed one by one give analyze_video's track and EAF."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.video = require(os.path.join(MEDIA, VIDEO), "sample video")
        cls.track = cls.analyzer.analyze_video(cls.video)

    @classmethod
    def tearDownClass(cls):
        cls.track.close()

    def push_all(self, stream, check_final=False):
        """Pushes every frame, in varied layouts (contiguous RGB, a BGR view, a crop of a larger
        buffer); with check_final, checks what is final after each push."""
        final = 0
        for image, index, time_ms in video_frames(self.video):
            if index % 3 == 1:
                stream.push(image[:, :, ::-1], time_ms, "bgr")
            elif index % 3 == 2:
                padded = np.zeros((image.shape[0] + 4, image.shape[1] + 6, 3), np.uint8)
                padded[2:-2, 3:-3] = image
                stream.push(padded[2:-2, 3:-3], time_ms)
            else:
                stream.push(image, time_ms)
            if check_final:
                frames = stream.final(final)
                self.assertEqual(final + len(frames), max(index + 1 - stream.latency, 0))
                if len(frames):
                    np.testing.assert_array_equal(frames.index, np.arange(final, final + len(frames)))
                    np.testing.assert_array_equal(frames.smoothed, self.track.smoothed[final:final + len(frames)])
                    np.testing.assert_array_equal(frames.extended, self.track.extended[final:final + len(frames)])
                final += len(frames)
        return final

    def test_stream_equals_analyze_video(self):
        t = self.track
        with self.analyzer.stream(self.video, t.video.fps, t.decode.container_frames) as stream:
            self.assertEqual(stream.latency, 5)
            final = self.push_all(stream, check_final=True)
            self.assertEqual(final, len(t) - 5)
            with stream.finish() as u:
                self.assertEqual(len(u), len(t))
                for name in ("index", "time_ms", "has_face", "boxes", "pose", "smoothed", "extended", "sources",
                             "features", "face_source", "pose_confidence", "visibility"):
                    np.testing.assert_array_equal(getattr(u, name), getattr(t, name), err_msg=name)
                np.testing.assert_array_equal(u.states.codes, t.states.codes)
                np.testing.assert_array_equal(u.states.confidence, t.states.confidence)
                self.assertEqual(u.video, t.video)
                self.assertEqual(u.decode, t.decode)
                self.assertEqual(u.occlusions, t.occlusions)
                self.assertEqual(self.eaf_text(u, "eaf_of_stream"), self.eaf_text(t, "eaf_of_file"))
            with self.assertRaises(slface.InvalidArgumentError) as caught:
                stream.push(np.zeros((300, 400, 3), np.uint8), 1e9)
            self.assertIn("finished", caught.exception.message)

    def eaf_text(self, track, folder):
        """The .eaf of `track` as `slface annotate` writes it, without its random URN."""
        os.makedirs(os.path.join(SCRATCH, folder), exist_ok=True)
        path = os.path.join(SCRATCH, folder, "cap13.eaf")
        track.write_eaf(path, overwrite=True)
        with open(path, encoding="utf-8") as f:
            lines = [line.replace("/" + folder + "/", "/FOLDER/") for line in f if 'NAME="URN"' not in line]
        return "".join(lines)

    def test_stream_refusals(self):
        with self.assertRaises(ValueError) as caught:
            self.analyzer.stream(fps=-1)
        self.assertIn("fps must be a finite number >= 0", str(caught.exception))
        with self.assertRaises(ValueError) as caught:
            self.analyzer.stream(container_frames=-3)
        self.assertIn("container_frames must be an int >= 0", str(caught.exception))
        with self.analyzer.stream(fps=25, container_frames=100) as stream:
            for i in range(10):
                stream.push(np.zeros((30, 40, 3), np.uint8), i * 40.0)
            with stream.finish() as short:
                self.assertEqual(short.decode, slface.DecodeInfo(10, 100, True))
        with self.analyzer.stream() as stream:
            with self.assertRaises(slface.InvalidArgumentError):
                stream.finish()  # no frame
            frame = np.zeros((30, 40, 3), np.uint8)
            stream.push(frame, 0.0)
            with self.assertRaises(slface.InvalidArgumentError) as caught:
                stream.push(frame, 0.0)  # not after the previous frame
            self.assertIn("time", caught.exception.message)
            with self.assertRaises(TypeError) as caught:
                stream.push(frame.astype(float), 40.0)
            self.assertIn("frame has dtype float64", str(caught.exception))
            self.assertEqual(stream.frames_pushed, 1)
            with stream.finish() as track:
                self.assertEqual(len(track), 1)
                self.assertFalse(track.has_face[0])

    def test_closing_the_analyzer_closes_its_stream(self):
        analyzer = slface.Analyzer()
        stream = analyzer.stream()
        analyzer.close()
        self.assertTrue(stream.closed)
        with self.assertRaises(ValueError):
            stream.push(np.zeros((30, 40, 3), np.uint8), 0.0)


class WriteEafTest(Base):
    """write_eaf's time series and merge (slface_track_write_eaf2)."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.track = cls.analyzer.analyze_video(clip())

    @classmethod
    def tearDownClass(cls):
        cls.track.close()

    def test_time_series_and_merge(self):
        folder = os.path.join(SCRATCH, "eaf2")
        os.makedirs(folder, exist_ok=True)
        eaf = os.path.join(folder, "clip.eaf")
        self.track.write_eaf(eaf)
        self.assertEqual(sorted(os.listdir(folder)), ["clip.eaf", "clip_timeseries.csv", "clip_tsconf.xml"])
        with open(os.path.join(folder, "clip_timeseries.csv")) as f:
            rows = f.read().strip().split("\n")
        self.assertEqual(len(rows), 1 + len(self.track))
        alone = os.path.join(folder, "alone.eaf")
        self.track.write_eaf(alone, time_series=False)
        self.assertFalse(os.path.exists(os.path.join(folder, "alone_timeseries.csv")))
        with self.assertRaises(slface.ExistsError):
            self.track.write_eaf(eaf)
        # Merging into an existing file: our own tiers clash unless replace_ours.
        merged = os.path.join(folder, "merged.eaf")
        with self.assertRaises(slface.ExistsError):
            self.track.write_eaf(merged, merge_into=alone)
        self.track.write_eaf(merged, merge_into=alone, replace_ours=True, time_series=False)
        with open(merged, encoding="utf-8") as f:
            self.assertIn('TIER_ID="HeadYaw"', f.read())
        with self.assertRaises(slface.IoError):
            self.track.write_eaf(os.path.join(folder, "x.eaf"), merge_into=os.path.join(folder, "missing.eaf"))

    def test_merge_into_a_linguists_file(self):
        sample = os.path.join(SHARED, "elan", "elan-sample-3.0.eaf")
        if not os.path.exists(sample):
            self.skipTest("no %s (SLFACE_SHARED_DIR)" % sample)
        folder = os.path.join(SCRATCH, "merge")
        os.makedirs(folder, exist_ok=True)
        out = os.path.join(folder, "merged.eaf")
        self.track.write_eaf(out, merge_into=sample, time_series=False)
        with open(sample, encoding="utf-8") as f:
            theirs = f.read()
        with open(out, encoding="utf-8") as f:
            merged = f.read()
        for tier in set(part.split('"')[0] for part in theirs.split('TIER_ID="')[1:]):
            self.assertIn('TIER_ID="%s"' % tier, merged)
        self.assertIn('TIER_ID="HeadYaw"', merged)
        # In place: the original is kept as .bak.
        copy = os.path.join(folder, "theirs.eaf")
        shutil.copyfile(sample, copy)
        self.track.write_eaf(copy, merge_into=copy, time_series=False)
        with open(copy + ".bak", encoding="utf-8") as f:
            self.assertEqual(f.read(), theirs)
        with open(copy, encoding="utf-8") as f:
            self.assertIn('TIER_ID="HeadYaw"', f.read())


class ExamplesTest(Base):
    def run_example(self, *args):
        return subprocess.run([sys.executable, os.path.join(require(EXAMPLES, "examples"), args[0])] + list(args[1:]),
                              capture_output=True, text=True, timeout=600)

    def test_headpose_example(self):
        photo("franck_01829.jpg")
        ppm = os.path.join(SCRATCH, "franck_01829.ppm")
        done = self.run_example("headpose.py", ppm, os.path.join(SCRATCH, "missing.ppm"))
        self.assertEqual(done.returncode, 1, done.stderr)
        lines = done.stdout.strip().split("\n")
        self.assertEqual(lines[0], "image,face,x,y,w,h,yaw,pitch,roll")
        faces = self.analyzer.analyze_image(slface.read_pnm(ppm))
        self.assertEqual(len(lines), 1 + len(faces))
        self.assertEqual([float(v) for v in lines[1].split(",")[6:]], [round(float(v), 2) for v in faces.pose[0]])
        self.assertIn("missing.ppm", done.stderr)

    def test_annotate_example(self):
        eaf = os.path.join(SCRATCH, "example.eaf")
        done = self.run_example("annotate.py", os.path.join(MEDIA, VIDEO), eaf)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("765 frames", done.stdout)
        self.assertTrue(os.path.exists(eaf))
        again = self.run_example("annotate.py", os.path.join(MEDIA, VIDEO), eaf)
        self.assertEqual(again.returncode, 1)
        self.assertIn("exists", again.stderr)

    def test_stream_example_from_a_pipe(self):
        eaf = os.path.join(SCRATCH, "streamed.eaf")
        video = os.path.join(MEDIA, VIDEO)
        frames = subprocess.Popen([require(VIDEO_FRAMES, "slface_video_frames"), video, "60"], stdout=subprocess.PIPE)
        done = subprocess.run([sys.executable, os.path.join(EXAMPLES, "stream.py"), "-", eaf, "--fps", "25",
                               "--media", video], stdin=frames.stdout, capture_output=True, text=True, timeout=600)
        frames.stdout.close()
        self.assertEqual(frames.wait(), 0)
        self.assertEqual(done.returncode, 0, done.stderr)
        rows = done.stdout.strip().split("\n")
        self.assertEqual(rows[0], "frame,time_ms,face,yaw,pitch,roll")
        self.assertEqual([int(r.split(",")[0]) for r in rows[1:]], list(range(60)))
        self.assertIn("60 frames", done.stderr)
        with open(eaf, encoding="utf-8") as f:
            self.assertIn(VIDEO, f.read())


def setUpModule():
    shutil.rmtree(SCRATCH, ignore_errors=True)  # what an interrupted earlier run left


def tearDownModule():
    if Base.analyzer is not None:
        Base.analyzer.close()
    shutil.rmtree(SCRATCH, ignore_errors=True)


if __name__ == "__main__":
    print("libslface %s from %s" % (slface.version(), slface.library_path()), flush=True)
    unittest.main(verbosity=2)
