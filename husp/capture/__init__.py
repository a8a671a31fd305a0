"""`husp capture`: a real scanner's images and the probe's pose recorded into a case
(docs/capture.md).

video.py (and video_av.py, video_dicom.py, video_stills.py) the video sources; poses.py the
pose sources; screen.py the image region, overlay mask and pixel spacing; part.py the part
folder written as the capture runs; recorder.py the loop with host-clock stamps and
progress; track.py the pose at any host time; calibration.py the temporal calibration
(video lag behind the probe); finish.py the case written from a part folder; cli.py the
command.
"""
