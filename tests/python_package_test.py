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
"""

import os
import shutil
import subprocess
import sys
import unittest

import numpy as np

sys.dont_write_bytecode = True
import slface  # noqa: E402

SCRATCH_ROOT = os.environ.get("SLFACE_TEST_SCRATCH") or os.path.join(os.getcwd(), "scratch")
SCRATCH = os.path.join(SCRATCH_ROOT, "python_package")
MEDIA = os.environ.get("SLFACE_MEDIA_DIR", "")
TO_PPM = os.environ.get("SLFACE_TEST_TO_PPM", "")
VIDEO_FRAMES = os.environ.get("SLFACE_TEST_VIDEO_FRAMES", "")
EXAMPLES = os.environ.get("SLFACE_EXAMPLES_DIR", "")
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
        self.track.write_eaf(eaf, overwrite=True, yaw_threshold=5.0)

    def test_cancel_and_bad_options(self):
        with self.assertRaises(slface.CancelledError):
            self.analyzer.analyze_video(self.video, lambda done, total: done >= 20)
        with self.assertRaises(slface.InvalidArgumentError):
            self.track.write_eaf(os.path.join(SCRATCH, "bad.eaf"), min_duration_ms=-1)
        with self.assertRaises(TypeError) as caught:
            self.track.write_eaf(12)
        self.assertIn("path must be a str, bytes or os.PathLike, not int", str(caught.exception))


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


def tearDownModule():
    if Base.analyzer is not None:
        Base.analyzer.close()
    shutil.rmtree(SCRATCH, ignore_errors=True)


if __name__ == "__main__":
    print("libslface %s from %s" % (slface.version(), slface.library_path()), flush=True)
    unittest.main(verbosity=2)
