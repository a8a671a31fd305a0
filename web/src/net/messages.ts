// The server's messages, both ways, and its HTTP answers the page reads (docs/architecture.md,
// "Server API"). Field spellings are exactly the server's.
//
// tests/test_web_messages.py parses this file and checks it against what the real server
// sends, so it keeps a regular shape:
// - every object shape is `export interface Name {` (optionally `extends Other`), one field a
//   line, `name: Type;` (required) or `name?: Type;` (the server may leave it out), closed by
//   `}` alone on its line; `/** */` and `//` comments may stand between fields;
// - a field whose type names an interface of this file (also as `Name[]`, `Name | null`) is
//   an object checked field by field; any other type (string, number, literals, tuples,
//   `Record<...>`) is not looked into;
// - `export type` lines hold only unions and maps of these interfaces.

// --- server → page -----------------------------------------------------------------------

export interface Pose {
  x_mm: number;
  y_mm: number;
  roll_deg: number;
  pitch_deg: number;
  yaw_deg: number;
  seq: number;
  t_src_ns: number;
  source: string;
  /** the probe's own force sensor (N); null: it has none (the page's keys press) */
  pressure_n: number | null;
}

/** A case of the library, as `hello`, `cases` and GET /api/cases list it. */
export interface CaseSummary {
  id: string;
  title: string;
  body_region: string;
  side: string;
  description: string;
  targets: number;
  /** the loader's message for a case that cannot be used (then only id and title count) */
  error?: string;
}

export interface HelloMessage {
  type: "hello";
  version: number;
  cases: CaseSummary[];
}

/** The library changed (a case added, changed or removed). */
export interface CasesMessage {
  type: "cases";
  cases: CaseSummary[];
}

/** A real probe's HELLO. */
export interface ProbeInfo {
  serial: string;
  firmware: string;
  protocol: number;
  /** null when the HELLO's is not a rate */
  sample_rate_hz: number | null;
}

export interface SourceStatus {
  kind: "none" | "serial" | "virtual" | "replay";
  label: string;
  state: string;
  detail: string;
  rate_hz: number;
  frames: number;
  drops: number;
  crc_errors: number;
  manual_orientation: boolean;
  /** the pad position comes from the probe's own motion sensor (MOTION frames): no Pointer Lock */
  pad_from_probe: boolean;
  /** a USB probe: the port in use (null while searching) */
  port?: string | null;
  probe?: ProbeInfo | null;
  /** the wire decoder's counters */
  decoder?: Record<string, number>;
  /** the virtual probe: its daemon's process id (null while it is not running) */
  pid?: number | null;
  restarts?: number;
  stream_error_reports?: number;
}

export interface StatusMessage {
  type: "status";
  source: SourceStatus;
  /** the file's name while recording, else null */
  recording: string | null;
  /** why the last recording stopped or could not start (disk full, no folder), else null */
  recording_error: string | null;
  clients: number;
  rejected_messages: number;
}

/** A pose while no case is selected (then no frames come). */
export interface PoseMessage {
  type: "pose";
  seq: number;
  t_src_ns: number;
  pose: Pose;
}

export interface Contour {
  name: string;
  kind: string;
  colour: string;
  /** closed polylines in image pixels [[col,row],...] */
  polylines: number[][][];
}

/** Signed errors from the pose to the target: what remains to do. */
export interface PoseDelta {
  x_mm: number;
  y_mm: number;
  roll_deg: number;
  pitch_deg: number;
  yaw_deg: number;
}

export interface Tolerance {
  position_mm: number;
  angle_deg: number;
}

export interface TargetState {
  id: string;
  name: string;
  /** the engine's: at the target, close (within 3x the tolerances), far */
  state: "at" | "close" | "far";
  distance_mm: number;
  angle_deg: number;
  tolerance: Tolerance;
  structures_missing: string[];
  delta: PoseDelta;
  /** [x0, y0, x1, y1] image pixels around the target's structures, or null */
  box: number[] | null;
  /** the target's image plane in the pad frame (four corners, mm) */
  plane: number[][];
}

/** What the console did to the image (husp/scanner/applied.py): the settings in force (a
 *  null frequency or focus: as recorded), where the image sits in depth once depth and zoom
 *  are applied, and the settings this image cannot change (a recorded frame's frequency and
 *  focus) with the words to show next to those knobs. */
export interface FrameConsole {
  preset: string;
  preset_title: string;
  depth_mm: number;
  frequency_mhz: number | null;
  focus_mm: number | null;
  gain_db: number;
  dynamic_range_db: number;
  tgc_db: number[];
  zoom: number;
  /** depth (mm) of the image's first row, lateral mm of its first column (zoom) */
  top_mm: number;
  left_mm: number;
  fixed: string[];
  fixed_note: string | null;
  /** a recorded frame's own depth (null: not a recording) */
  recorded_depth_mm: number | null;
  /** the first row past the recording (the scanner's noise floor below it), or null */
  beyond_row: number | null;
  beyond_note: string | null;
}

/** The JSON header of a binary image frame (husp/server/frames.py). */
export interface FrameMeta {
  type: "frame";
  case: string;
  seq: number;
  t_src_ns: number;
  t_sent_ns: number;
  pose: Pose;
  width: number;
  height: number;
  /** "gpu": no pixels, the page draws the image itself from `gpu` (gpu/reslice.ts) */
  encoding: "raw" | "png" | "gpu";
  spacing_mm: [number, number];
  depth_mm: number;
  width_mm: number;
  /** "frame" (the nearest recorded frame) or "volume" (a reslice) */
  source: string;
  frame_index: number | null;
  plane: number[][];
  console: FrameConsole | null;
  tissue: TissueState;
  /** only when the page asked for contours (on the wire each has `points`, its polylines'
   *  lengths, instead of `polylines`: the points follow the pixels as int32 tenths of a
   *  pixel, and decodeFrame puts them back here; husp/server/frames.py) */
  contours?: Contour[];
  target: TargetState | null;
  /** only while the page's Doppler is on over a case with flow: its map ends the message */
  doppler?: DopplerHeader;
  /** only for a frame the page draws itself (encoding "gpu"; husp/server/volume.py) */
  gpu?: GpuSlice;
  /** such a frame with contours asked: each structure in view, its one polyline its label
   *  box, for its name over the shader's outlines */
  names?: Contour[];
}

/** What the page's reslice needs of a frame: each grid's image pixel (u, v, 0, 1) -> voxel
 *  index (i, j, k) transform, row-major 4×4, the beam's unit direction (recording frame) and
 *  the version of the volume they are for. */
export interface GpuSlice {
  to_grey: number[][];
  to_labels: number[][] | null;
  to_fibres: number[][] | null;
  beam: [number, number, number];
  /** the ETag of the volume answer these transforms are for */
  volume: string;
  /** pressed or beating tissue: the models the page computes the sampling map from
   *  (husp/tissue/page_warp.py); null at rest (the plain reslice) */
  warp: GpuWarp | null;
}

/** The tissue's sampling map of a frame the page draws, as its models' inputs. */
export interface GpuWarp {
  /** each artery where the image shows it: [column, row, radius_px], image pixels */
  arteries: [number, number, number][];
  /** how far the arteries' radii have grown (a fraction) at the frame's heart phase */
  widening: number;
  /** the displacement is gone this many radii from an artery's centre */
  taper_radii: number;
  /** under a force: the columns of springs (null without one) */
  compression: GpuCompression | null;
}

/** The compression's inputs (husp/tissue/compression.py source_rows; gpu/compression.ts). */
export interface GpuCompression {
  /** the image's rows */
  height: number;
  /** the rows of the deeper label image the columns are solved down */
  source_rows: number;
  /** the image columns solved (increasing; the rest linear between) */
  columns: number[];
  /** the lateral spread's taps across the solved columns (odd count) */
  weights: number[];
  /** per label value: its strain at this force (float32), and whether it is bone */
  strains: number[];
  rigid: boolean[];
  /** per solved column: [start row, label, start row, label, ...] down the source rows */
  runs: number[][];
}

/** The Doppler box of a frame (husp/scanner/doppler.py): the map after the pixels holds n int8
 *  velocities (v / scale × 127, + towards the probe, 0 = no colour) then n uint8 powers,
 *  n = (c1 − c0)·(r1 − r0), row-major. */
export interface DopplerHeader {
  mode: "colour" | "power";
  /** [c0, r0, c1, r1] image pixels around the box, the ends excluded */
  box_px: [number, number, number, number];
  /** the console's box [x0, z0, x1, z1] image mm; steered, a parallelogram whose sides lean
   *  by steer_deg (the bottom edge (z1 − z0)·tan(steer) to the right) */
  box_mm: [number, number, number, number];
  scale_cm_s: number;
  steer_deg: number;
}

/** The pressure gauge's part of a frame (docs/tissue.md §1). */
export interface TissueState {
  pressure_n: number;
  pressure_word: "light" | "moderate" | "firm";
  /** false: a recorded frame, shown as recorded whatever the force */
  deformable: boolean;
  /** an artery in view beats: a still probe's image changes */
  pulsing: boolean;
  /** the heart's phase the image was made at, 0 (start of systole) to 1 (husp.tissue.pulse) */
  heart_phase?: number;
}

export interface PongMessage {
  type: "pong";
  t_page_ms: number;
  t_server_ns: number;
}

/** The selection took effect; or, unasked, a replay opened the case (and target) it was recorded on. */
export interface CaseMessage {
  type: "case";
  id: string | null;
  target?: string | null;
}

/** A message of the page was rejected (or a recording failed). */
export interface ErrorMessage {
  type: "error";
  message: string;
}

/** An exercise attempt: `running` (what it asks: `question` for identify, the structure to
 *  highlight for name_structure with its `choices`), or `done`, judged (its id in the history,
 *  passed, score 0–100, the metrics of docs/assessment.md; at a course step, `step_passed`:
 *  judged against the step's standard). */
export interface ExerciseMessage {
  type: "exercise";
  state: "running" | "done";
  exercise: "find_view" | "identify" | "name_structure" | "measure";
  mode: "practice" | "exam";
  case: string;
  target: string;
  trainee: string;
  hold_s: number;
  question: string | null;
  choices: string[];
  step: number | null;
  /** measure: what to measure of `question` (area, or its greatest diameter) */
  quantity: "area" | "distance" | null;
  attempt?: number | null;
  step_passed?: boolean | null;
  passed?: boolean | null;
  score?: number | null;
  answer?: string | null;
  metrics?: Record<string, number | null>;
  measurement?: AttemptMeasurement | null;
}

/** A measure attempt's answer, judged against the structure's true size on the frozen plane
 *  (husp/assess/measure.py). */
export interface AttemptMeasurement {
  quantity: "area" | "distance";
  structure: string;
  unit: string;
  value: number;
  truth: number;
  rel_error: number;
  tolerance: number;
  passed: boolean;
}

/** The text messages by their `type`. */
export type ServerMessages = {
  hello: HelloMessage;
  cases: CasesMessage;
  status: StatusMessage;
  pose: PoseMessage;
  pong: PongMessage;
  case: CaseMessage;
  error: ErrorMessage;
  exercise: ExerciseMessage;
};
export type ServerMessage = ServerMessages[keyof ServerMessages];

// --- page → server -----------------------------------------------------------------------

export interface PingMessage {
  type: "ping";
  t_page_ms: number;
}

/** The frame is on the page's canvas: releases the next one. */
export interface AckMessage {
  type: "ack";
  seq: number;
}

/** The animation frame that painted it, in the server's clock; for a frame also when its
 *  message was handled and when its pixels were on the canvas (the page's stages). */
export interface DrawnMessage {
  type: "drawn";
  seq: number;
  t_drawn_server_ns: number;
  t_received_server_ns?: number;
  t_canvas_server_ns?: number;
}

/** The colour box in image mm: lateral from the image's left edge, depth from the skin. */
export interface DopplerBox {
  x0_mm: number;
  z0_mm: number;
  x1_mm: number;
  z1_mm: number;
}

/** The page's Doppler controls (each optional): mode, box, steering (−25…25°), scale (cm/s). */
export interface DopplerMessage {
  type: "doppler";
  mode?: "off" | "colour" | "power";
  box?: DopplerBox;
  steer_deg?: number;
  scale_cm_s?: number;
}

export interface SelectCaseMessage {
  type: "select_case";
  id: string | null;
}

export interface OptionsMessage {
  type: "options";
  contours: boolean;
  target: string | null;
  encoding: "raw" | "png";
  /** the page reslices on its GPU the frames it can (it has the case's volume) */
  gpu?: boolean;
}

export interface PadMessage {
  type: "pad";
  x_mm: number;
  y_mm: number;
}

/** No-hardware mode only (ignored otherwise). */
export interface OrientMessage {
  type: "orient";
  roll_deg: number;
  pitch_deg: number;
  yaw_deg: number;
}

/** The force the trainee presses with (keys J/K, the wheel over the image), newtons. */
export interface PressureMessage {
  type: "pressure";
  pressure_n: number;
}

export interface RecentreMessage {
  type: "recentre";
}

export interface SetSourceMessage {
  type: "set_source";
  spec: string;
}

export interface RecordMessage {
  type: "record";
  on: boolean;
  trainee?: string | null;
  exercise?: string | null;
}

/** Start an attempt on the page's case at `target` (null: the page's target). Under a course,
 *  `step` (0-based) names the step, whose target, exercise and mode then apply. */
export interface ExerciseStartMessage {
  type: "exercise_start";
  exercise: "find_view" | "identify" | "name_structure" | "measure";
  mode: "practice" | "exam";
  trainee: string;
  target: string | null;
  hold_s?: number;
  step?: number | null;
  /** measure: "area" (the default) or "distance" */
  quantity?: "area" | "distance" | null;
}

/** Exam: the trainee says she has the view; the attempt is judged now. */
export interface ExerciseDeclareMessage {
  type: "exercise_declare";
}

/** Identify: the click, in image pixels of the image shown; name_structure: the name chosen. */
export interface ExerciseAnswerMessage {
  type: "exercise_answer";
  col?: number;
  row?: number;
  structure?: string;
  measurement?: MeasureAnswer;
}

/** Measure: the value (mm² or mm), the frozen frame's pose (as its header gave it), and the
 *  measurement's centre in image pixels (which outline it is of) or null. */
export interface MeasureAnswer {
  value: number;
  pose: TargetPose;
  centre: number[] | null;
}

export interface ExerciseStopMessage {
  type: "exercise_stop";
}

/** The console's knobs (husp/scanner/state.py ConsoleSettings); a field left out keeps its
 *  default, a null depth, frequency or focus takes the case's or the preset's. */
export interface ConsoleSettings {
  preset?: string | null;
  depth_mm?: number | null;
  frequency_mhz?: number | null;
  focus_mm?: number | null;
  gain_db?: number;
  dynamic_range_db?: number;
  tgc_db?: number[];
  zoom?: number;
  zoom_centre_mm?: [number, number] | null;
  doppler?: "off" | "colour" | "power";
  doppler_box?: { x0_mm: number; z0_mm: number; x1_mm: number; z1_mm: number };
  steer_deg?: number;
  scale_cm_s?: number;
}

/** Sets the page's console: its frames are rendered with these settings from now on. */
export interface ConsoleMessage {
  type: "console";
  settings: ConsoleSettings;
}

export type PageMessage =
  | PingMessage
  | AckMessage
  | DrawnMessage
  | SelectCaseMessage
  | OptionsMessage
  | PadMessage
  | OrientMessage
  | PressureMessage
  | RecentreMessage
  | SetSourceMessage
  | RecordMessage
  | DopplerMessage
  | ExerciseStartMessage
  | ExerciseDeclareMessage
  | ExerciseAnswerMessage
  | ExerciseStopMessage
  | ConsoleMessage;

// --- HTTP answers ------------------------------------------------------------------------

/** Words for the pad's axes in this case's anatomy (null: the page's generic words). */
export interface AxisWords {
  plus_x: string;
  minus_x: string;
  plus_y: string;
  minus_y: string;
}

export interface CasePad {
  x_range_mm: [number, number];
  y_range_mm: [number, number];
  pad_to_recording: number[][];
  axis_words: AxisWords | null;
}

export interface CaseProbe {
  width_mm: number;
  depth_mm: number;
  mm_per_px: number;
}

export interface CaseStructure {
  name: string;
  kind: string;
  colour: string;
  description: string;
}

export interface TargetPose {
  x_mm: number;
  y_mm: number;
  roll_deg: number;
  pitch_deg: number;
  yaw_deg: number;
}

export interface CaseTarget {
  id: string;
  title: string;
  description: string;
  pose: TargetPose;
  tolerance_mm: number;
  tolerance_deg: number;
  required_structures: string[];
  plane: number[][];
}

export interface CaseTeaching {
  anatomy: string;
  reading: string;
  mistakes: string;
}

/** A scanner preset (husp/scanner/presets.py). */
export interface ConsolePreset {
  id: string;
  title: string;
  use: string;
  frequency_mhz: number;
  depth_mm: number;
  focus_mm: number;
  gain_db: number;
  dynamic_range_db: number;
  tgc_db: number[];
}

/** The presets, and the one the case opens with. */
export interface CaseConsole {
  preset: string;
  presets: ConsolePreset[];
}

/** GET /api/cases/{id} */
export interface CaseInfo {
  id: string;
  title: string;
  body_region: string;
  side: string;
  description: string;
  pad: CasePad;
  probe: CaseProbe;
  image_source: string;
  console: CaseConsole;
  structures: CaseStructure[];
  targets: CaseTarget[];
  teaching: CaseTeaching;
}

export interface AnatomyMeshRef {
  name: string;
  kind: string;
  colour: string;
  /** relative to api/cases/{id}/ */
  url: string;
}

/** GET /api/cases/{id}/anatomy */
export interface AnatomyIndex {
  frame: "pad";
  units: "mm";
  meshes: AnatomyMeshRef[];
}

export interface SerialPort {
  device: string;
  description: string;
}

/** GET /api/ports */
export interface PortsAnswer {
  ports: SerialPort[];
  recordings: string[];
}

// --- the authoring studio (husp author; husp/server/author.py, shapes.author_state) -----

export interface AuthorStructure {
  name: string;
  kind: string;
  colour: string;
  description?: string;
  label?: number;
  /** a vessel's blood flow (docs/case-format.md §5b), kept as the case has it */
  flow?: VesselFlow;
}

export interface VesselFlow {
  waveform: "arterial" | "venous";
  peak_cm_s: number;
}

export interface AuthorTarget {
  id: string;
  title: string;
  description: string;
  pose: TargetPose;
  tolerance_mm?: number;
  tolerance_deg?: number;
  required_structures: string[];
}

/** The case being edited; keyframes: structure → frame index → polylines [[col, row], …] */
export interface AuthorDocument {
  id: string;
  title: string;
  description: string;
  body_region: string;
  side: string;
  axis_words: AxisWords | null;
  structures: AuthorStructure[];
  targets: AuthorTarget[];
  teaching: CaseTeaching;
  keyframes: Record<string, Record<string, number[][][]>>;
}

/** A case loader's message: file, field (e.g. targets[0].tolerance_mm), message */
export interface AuthorProblem {
  file: string;
  field: string | null;
  message: string;
  text: string;
}

export interface AuthorFrames {
  count: number;
  width: number;
  height: number;
  /** each frame's recorded pose on the pad: [x_mm, y_mm, yaw_deg] */
  poses: number[][];
}

export interface AuthorRange {
  x_range_mm: [number, number];
  y_range_mm: [number, number];
}

export interface AuthorSession {
  doc: AuthorDocument;
  frames: AuthorFrames | null;
  pad: AuthorRange;
  probe: CaseProbe;
  has_volume: boolean;
  /** what Place on body was last given, null before it */
  placement: { region: string; side: string; sweep: string } | null;
  problems: AuthorProblem[];
  version: number;
  dirty: boolean;
  can_undo: boolean;
  can_redo: boolean;
  saved: string | null;
}

/** GET /api/author and the answer of every edit */
export interface AuthorState {
  library: string;
  kinds: string[];
  sides: string[];
  palette: string[];
  /** the regions and sweep directions place_on_body takes */
  regions: string[];
  sweeps: string[];
  session: AuthorSession | null;
}

/** POST /api/author/upload */
export interface AuthorUpload {
  upload: string;
  name: string;
  kind: "recording" | "case" | "config";
  size: number;
  frames: string[];
}

export interface AuthorContour {
  polylines: number[][][];
  keyframe: boolean;
}

/** GET /api/author/frames/{n}/contours */
export interface AuthorContours {
  frame: number;
  contours: Record<string, AuthorContour>;
}

/** GET /api/trainees */
export interface TraineesAnswer {
  trainees: TraineeSummary[];
}

export interface TraineeSummary {
  name: string;
  attempts: number;
}

/** GET /api/attempts (?trainee=&case=&exercise=): oldest first, without tracks. */
export interface AttemptsAnswer {
  attempts: AttemptSummary[];
}

export interface AttemptSummary {
  id: number;
  trainee: string;
  case: string;
  target: string;
  exercise: "find_view" | "identify" | "name_structure" | "measure";
  mode: "practice" | "exam";
  started_at: number;
  passed: boolean | null;
  score: number | null;
  metrics: Record<string, number | null>;
  measurement: AttemptMeasurement | null;
}

/** GET /api/attempts/{id}: the attempt with its pose track and events. */
export interface AttemptDetail extends AttemptSummary {
  track: Record<string, number | string | boolean>[];
  events: Record<string, unknown>[];
}

/** GET /api/course (?trainee=): the course the app follows (husp serve --course), null when
 *  none, with the trainee's standing on each step (docs/assessment.md §7–8). */
export interface CourseAnswer {
  course: CourseInfo | null;
}

export interface CourseInfo {
  title: string;
  /** a step is mastered when its last this many attempts passed its standard */
  mastery_run: number;
  steps: CourseStep[];
}

export interface CourseStep {
  /** 0-based, as exercise_start's `step` */
  index: number;
  case: string;
  target: string;
  exercise: "find_view" | "identify" | "name_structure" | "measure";
  mode: "practice" | "exam";
  standard: CourseStandard;
  attempts: number;
  passed: number;
  mastered: boolean;
  unlocked: boolean;
  verdicts: StepVerdict[];
}

/** The step's pass standard: the exercise's own verdict, and with `metric` also that metric
 *  (or the score) on the passing side of `cut`. */
export interface CourseStandard {
  metric: string | null;
  cut: number | null;
  lower_is_better: boolean;
  text: string;
}

/** One of the trainee's attempts at the step, judged against the step's standard. */
export interface StepVerdict {
  attempt: number;
  passed: boolean;
}
