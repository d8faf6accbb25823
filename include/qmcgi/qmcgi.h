/*
 * libqmcgi umbrella header: includes every module's header.
 * A program that uses one module may include that header alone.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_QMCGI_H
#define QMCGI_QMCGI_H

#include "qmcgi/common.h"
#include "qmcgi/seq.h"
#include "qmcgi/ward.h"
#include "qmcgi/image.h"
#include "qmcgi/bsp.h"
#include "qmcgi/photonmap.h"
#include "qmcgi/scene.h"
#include "qmcgi/gi.h"

#endif /* QMCGI_QMCGI_H */
