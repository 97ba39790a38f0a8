/*
 * lf_app — the controller behind the rig's wire protocol: an lfp_app (board/lfproto/lfproto.h)
 * whose callbacks are lf_controller's. CONFIG keys are FirmwareConfig's field names
 * (docs/protocol.md); the last CONFIG (apply) runs lf_controller_init.
 *
 *     lfp_app *app = lf_app();            // static, one per board
 *     lfp_board_init(&board, hal, app);
 */
#ifndef LF_APP_H
#define LF_APP_H

#include "lfproto.h"

lfp_app *lf_app(void);

#endif
