# The paper's artificial marker occlusion: every tag's detections withheld for the whole run,
# from localization and from the docking checks alike.
- {type: marker_occlusion}
