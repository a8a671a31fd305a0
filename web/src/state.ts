// What the page knows, in one object (window.husp: for the browser tests and the curious).

import type { CaseInfo, CaseSummary, FrameMeta, Pose, StatusMessage, TargetState } from "./net/messages";
import { DEFAULT_WORDS, type PadWords } from "./aids/path";
import type { Tab } from "./panels/teaching";

export interface AppState {
  cases: CaseSummary[];
  /** the case in use */
  info: CaseInfo | null;
  pose: Pose | null;
  status: StatusMessage | null;
  target: TargetState | null;
  targetId: string | null;
  /** the orientation the keys and drags set (no-hardware mode), degrees */
  manual: { roll: number; pitch: number; yaw: number };
  showPath: boolean;
  words: PadWords;
  tab: Tab;
  framesDrawn: number;
  lastMeta: FrameMeta | null;
  /** an exam attempt runs: no footprint, box, badge or path */
  exam: boolean;
}

export function initialState(): AppState {
  return {
    cases: [],
    info: null,
    pose: null,
    status: null,
    target: null,
    targetId: null,
    manual: { roll: 0, pitch: 0, yaw: 0 },
    showPath: true,
    words: DEFAULT_WORDS,
    tab: "anatomy",
    framesDrawn: 0,
    lastMeta: null,
    exam: false,
  };
}

/** A case the library can load. */
export const usable = (c: CaseSummary | undefined): boolean => !!c && !c.error;
