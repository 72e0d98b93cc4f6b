// libtracevol_video_ffmpeg.so: the video encoder of core/video/video_codec.h on FFmpeg's
// libavformat (MP4, WebM), libavcodec (libx264 H.264, else MPEG-4 part 2; libvpx-vp9) and
// libswscale (RGB to BT.709 YUV 4:2:0), loaded by video_module.cpp with dlopen only when a video
// is written. It exports one symbol (the entry of video_codec.h) and catches everything: no
// exception leaves it.
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/video/video_codec.h"

namespace tracevol::video_codec {
namespace {

// FFmpeg reports through av_log, process-wide: the last error-level line of this thread is kept
// for the Status message (x264's "width not divisible by 2" says more than EINVAL), and nothing
// is printed (the CLI and the server say what failed, once).
thread_local std::string t_last_log;

void log_callback(void* avcl, int level, const char* fmt, va_list args) {
    if (level > AV_LOG_ERROR) return;
    char line[1024];
    int prefix = 1;
    av_log_format_line2(avcl, level, fmt, args, line, sizeof line, &prefix);
    std::string text(line);
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    if (!text.empty()) t_last_log = text;
}

std::string av_error(int code) {
    char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
    av_strerror(code, buf, sizeof buf);
    std::string s = buf;
    if (!t_last_log.empty()) s += " (" + t_last_log + ")";
    return s;
}

Status failure(ErrorKind kind, std::string message) {
    return Status{false, kind, std::move(message)};
}

template <typename Body>
Status guarded(Body&& body) {
    try {
        return body();
    } catch (const std::exception& e) {
        return failure(ErrorKind::Internal, std::string("the video encoder threw: ") + e.what());
    } catch (...) {
        return failure(ErrorKind::Internal, "the video encoder threw a non-standard exception");
    }
}

// The test hook of docs/testing.md: encoders named in TRACEVOL_VIDEO_AVOID_ENCODERS (a comma-
// separated list, "libx264") count as missing, so that the MPEG-4 fallback of an MP4 runs on a
// machine whose FFmpeg has libx264.
bool avoided(const char* name) {
    const char* list = std::getenv("TRACEVOL_VIDEO_AVOID_ENCODERS");
    if (!list) return false;
    const std::string_view all(list), want(name);
    for (std::size_t at = 0; at <= all.size();) {
        const std::size_t comma = std::min(all.find(',', at), all.size());
        if (all.substr(at, comma - at) == want) return true;
        at = comma + 1;
    }
    return false;
}

const AVCodec* encoder_named(const char* name) {
    return avoided(name) ? nullptr : avcodec_find_encoder_by_name(name);
}

// quality 0..100 (100 best) onto a codec scale whose `best` end is its lowest number.
int scaled(int quality, int best, int worst) {
    const int q = std::clamp(quality, 0, 100);
    return best + int(std::lround((worst - best) * (100 - q) / 100.0));
}

class FfmpegEncoder final : public Encoder {
public:
    ~FfmpegEncoder() override {
        // An encoder given up before finish(): close the file (the caller removes it).
        if (fmt_ && fmt_->pb && !closed_) avio_closep(&fmt_->pb);
        sws_freeContext(sws_);
        av_frame_free(&frame_);
        av_packet_free(&packet_);
        avcodec_free_context(&enc_);
        avformat_free_context(fmt_);
    }

    Status open(const std::string& path, const Settings& s, StreamInfo* info) {
        t_last_log.clear();
        in_w_ = s.width;
        in_h_ = s.height;
        const bool webm = s.container == Container::Webm;
        const AVCodec* codec = nullptr;
        if (webm) {
            codec = encoder_named("libvpx-vp9");
            if (!codec)
                return failure(ErrorKind::Unsupported,
                               "this FFmpeg has no VP9 encoder (libvpx-vp9): WebM cannot be "
                               "written; use \"format\": \"mp4\"");
        } else {
            // H.264 where FFmpeg was built with libx264 (Debian's is); else MPEG-4 part 2,
            // which every libavcodec has.
            codec = encoder_named("libx264");
            if (!codec) codec = encoder_named("mpeg4");
            if (!codec)
                return failure(ErrorKind::Unsupported,
                               "this FFmpeg has neither libx264 nor an MPEG-4 encoder");
        }
        const bool vp9 = codec->id == AV_CODEC_ID_VP9;
        // 4:2:0 needs even sizes in H.264 and MPEG-4 part 2 (their crop is in 2-pixel units);
        // VP9 codes any size. The conversion to YUV always runs at the even size: libswscale
        // gets the last chroma column of an odd width wrong (it averages in a pixel beyond the
        // row: the right edge turns a different hue), so the frame is padded for it and VP9
        // is given the odd size over the same planes.
        even_w_ = (in_w_ + 1) / 2 * 2;
        even_h_ = (in_h_ + 1) / 2 * 2;
        width_ = vp9 ? in_w_ : even_w_;
        height_ = vp9 ? in_h_ : even_h_;

        int rc =
            avformat_alloc_output_context2(&fmt_, nullptr, webm ? "webm" : "mp4", path.c_str());
        if (rc < 0 || !fmt_)
            return failure(ErrorKind::Unsupported,
                           "no " + std::string(webm ? "WebM" : "MP4") + " muxer: " + av_error(rc));
        // No random segment UIDs (Matroska), no version strings: same frames, same bytes.
        fmt_->flags |= AVFMT_FLAG_BITEXACT;

        enc_ = avcodec_alloc_context3(codec);
        if (!enc_) return failure(ErrorKind::LimitExceeded, "out of memory for the encoder");
        enc_->width = width_;
        enc_->height = height_;
        enc_->pix_fmt = AV_PIX_FMT_YUV420P;
        enc_->time_base = AVRational{s.fps_den, s.fps_num};
        enc_->framerate = AVRational{s.fps_num, s.fps_den};
        enc_->sample_aspect_ratio = AVRational{1, 1};
        // A key frame every 2 seconds: a browser seeking decodes at most that much.
        enc_->gop_size = std::max(1, int(std::lround(2.0 * s.fps_num / s.fps_den)));
        enc_->thread_count = s.threads;
        // sRGB frames: BT.709 primaries and matrix, limited range, the sRGB transfer curve.
        enc_->color_primaries = AVCOL_PRI_BT709;
        enc_->color_trc = AVCOL_TRC_IEC61966_2_1;
        enc_->colorspace = AVCOL_SPC_BT709;
        enc_->color_range = AVCOL_RANGE_MPEG;
        enc_->flags |= AV_CODEC_FLAG_BITEXACT;
        if (fmt_->oformat->flags & AVFMT_GLOBALHEADER) enc_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;

        AVDictionary* opts = nullptr;
        info->codec = avcodec_get_name(codec->id);
        info->encoder = codec->name;
        if (vp9) {
            info->crf = scaled(s.quality, 0, 63);
            av_dict_set_int(&opts, "crf", info->crf, 0);
            enc_->bit_rate = 0;  // constant quality
            av_dict_set(&opts, "deadline", "good", 0);
            av_dict_set_int(&opts, "cpu-used", 4, 0);  // 1.5x faster than 2, 3% larger (720p)
            av_dict_set_int(&opts, "row-mt", 1, 0);
        } else if (codec->id == AV_CODEC_ID_H264) {
            info->crf = scaled(s.quality, 0, 51);
            av_dict_set_int(&opts, "crf", info->crf, 0);
            av_dict_set(&opts, "preset", "medium", 0);
        } else {
            info->qscale = scaled(s.quality, 1, 31);
            enc_->flags |= AV_CODEC_FLAG_QSCALE;
            enc_->global_quality = FF_QP2LAMBDA * info->qscale;
        }
        rc = avcodec_open2(enc_, codec, &opts);
        av_dict_free(&opts);
        if (rc < 0)
            return failure(ErrorKind::Unsupported,
                           "cannot open the " + info->encoder + " encoder: " + av_error(rc));
        info->width = width_;
        info->height = height_;

        stream_ = avformat_new_stream(fmt_, nullptr);
        if (!stream_) return failure(ErrorKind::LimitExceeded, "out of memory for the stream");
        rc = avcodec_parameters_from_context(stream_->codecpar, enc_);
        if (rc < 0) return failure(ErrorKind::Internal, "codec parameters: " + av_error(rc));
        stream_->time_base = enc_->time_base;
        stream_->avg_frame_rate = enc_->framerate;
        stream_->r_frame_rate = enc_->framerate;

        rc = avio_open(&fmt_->pb, path.c_str(), AVIO_FLAG_WRITE);
        if (rc < 0) return failure(ErrorKind::Io, "cannot open for writing: " + av_error(rc));
        AVDictionary* mux = nullptr;
        // The index first, so that a browser can seek before it has the whole file.
        if (!webm) av_dict_set(&mux, "movflags", "+faststart", 0);
        rc = avformat_write_header(fmt_, &mux);
        av_dict_free(&mux);
        if (rc < 0) return failure(ErrorKind::Io, "cannot write the header: " + av_error(rc));

        frame_ = av_frame_alloc();
        packet_ = av_packet_alloc();
        if (!frame_ || !packet_) return failure(ErrorKind::LimitExceeded, "out of memory");
        if (Status st = allocate_frame(); !st.ok) return st;

        sws_ =
            sws_getContext(even_w_, even_h_, AV_PIX_FMT_RGB24, even_w_, even_h_, AV_PIX_FMT_YUV420P,
                           SWS_BICUBIC | SWS_ACCURATE_RND, nullptr, nullptr, nullptr);
        if (!sws_) return failure(ErrorKind::Unsupported, "libswscale cannot convert RGB24 to YUV");
        // RGB in (full range) to BT.709 limited-range YUV, as the stream is tagged.
        sws_setColorspaceDetails(sws_, sws_getCoefficients(SWS_CS_ITU709), 1,
                                 sws_getCoefficients(SWS_CS_ITU709), 0, 0, 1 << 16, 1 << 16);
        if (even_w_ != in_w_ || even_h_ != in_h_)
            padded_.resize(std::size_t(even_w_) * even_h_ * 3);
        return {};
    }

    Status add_frame(const std::uint8_t* rgb, int stride) override {
        return guarded([&] {
            t_last_log.clear();
            if (closed_) return failure(ErrorKind::Internal, "add_frame after finish");
            const std::uint8_t* src = rgb;
            int src_stride = stride;
            if (!padded_.empty()) {
                // The last column and row repeated: an even size that decodes like the frame.
                const std::size_t row = std::size_t(even_w_) * 3;
                for (int y = 0; y < even_h_; ++y) {
                    std::uint8_t* d = padded_.data() + std::size_t(y) * row;
                    const std::uint8_t* s = rgb + std::size_t(std::min(y, in_h_ - 1)) * stride;
                    std::memcpy(d, s, std::size_t(in_w_) * 3);
                    for (int x = in_w_; x < even_w_; ++x)
                        std::memcpy(d + std::size_t(x) * 3, s + std::size_t(in_w_ - 1) * 3, 3);
                }
                src = padded_.data();
                src_stride = int(row);
            }
            // av_frame_make_writable would copy at the frame's (odd) size: a new buffer at the
            // even size instead while the encoder still holds the last one.
            if (!av_frame_is_writable(frame_)) {
                av_frame_unref(frame_);
                if (Status st = allocate_frame(); !st.ok) return st;
            }
            const std::uint8_t* planes[1] = {src};
            const int strides[1] = {src_stride};
            sws_scale(sws_, planes, strides, 0, even_h_, frame_->data, frame_->linesize);
            frame_->pts = next_pts_++;
            const int rc = avcodec_send_frame(enc_, frame_);
            if (rc < 0) return failure(ErrorKind::Io, "cannot encode a frame: " + av_error(rc));
            return drain();
        });
    }

    Status finish(std::int64_t* frames_written) override {
        return guarded([&] {
            t_last_log.clear();
            if (closed_) return failure(ErrorKind::Internal, "finish twice");
            int rc = avcodec_send_frame(enc_, nullptr);
            if (rc < 0) return failure(ErrorKind::Io, "cannot flush the encoder: " + av_error(rc));
            if (Status st = drain(); !st.ok) return st;
            rc = av_write_trailer(fmt_);
            if (rc < 0) return failure(ErrorKind::Io, "cannot write the trailer: " + av_error(rc));
            rc = avio_closep(&fmt_->pb);
            closed_ = true;
            if (rc < 0) return failure(ErrorKind::Io, "cannot close: " + av_error(rc));
            *frames_written = packets_;
            return Status{};
        });
    }

private:
    // The frame's planes at the even size, its size the encoder's (VP9's odd size is the
    // top-left of the even planes, as a crop is), tagged as the stream is.
    Status allocate_frame() {
        frame_->format = enc_->pix_fmt;
        frame_->width = even_w_;
        frame_->height = even_h_;
        frame_->color_primaries = enc_->color_primaries;
        frame_->color_trc = enc_->color_trc;
        frame_->colorspace = enc_->colorspace;
        frame_->color_range = enc_->color_range;
        const int rc = av_frame_get_buffer(frame_, 0);
        if (rc < 0) return failure(ErrorKind::LimitExceeded, "frame buffer: " + av_error(rc));
        frame_->width = width_;
        frame_->height = height_;
        return {};
    }

    // Every packet the encoder has ready, into the file.
    Status drain() {
        for (;;) {
            int rc = avcodec_receive_packet(enc_, packet_);
            if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return {};
            if (rc < 0) return failure(ErrorKind::Io, "the encoder failed: " + av_error(rc));
            av_packet_rescale_ts(packet_, enc_->time_base, stream_->time_base);
            packet_->stream_index = stream_->index;
            ++packets_;
            rc = av_interleaved_write_frame(fmt_, packet_);  // takes the packet's data
            if (rc < 0) return failure(ErrorKind::Io, "cannot write a packet: " + av_error(rc));
        }
    }

    AVFormatContext* fmt_ = nullptr;
    AVCodecContext* enc_ = nullptr;
    AVStream* stream_ = nullptr;
    SwsContext* sws_ = nullptr;
    AVFrame* frame_ = nullptr;
    AVPacket* packet_ = nullptr;
    std::vector<std::uint8_t> padded_;
    int in_w_ = 0, in_h_ = 0, even_w_ = 0, even_h_ = 0, width_ = 0, height_ = 0;
    std::int64_t next_pts_ = 0, packets_ = 0;
    bool closed_ = false;
};

std::string version_text(const char* name, unsigned v) {
    return std::string(name) + " " + std::to_string(v >> 16) + "." +
           std::to_string((v >> 8) & 255) + "." + std::to_string(v & 255);
}

class FfmpegCodec final : public Codec {
public:
    FfmpegCodec() { av_log_set_callback(log_callback); }

    std::string library_version() const override {
        return version_text("libavformat", avformat_version()) + ", " +
               version_text("libavcodec", avcodec_version()) + ", " +
               version_text("libswscale", swscale_version());
    }

    Status open(const std::string& path, const Settings& s, std::unique_ptr<Encoder>* out,
                StreamInfo* info) override {
        return guarded([&] {
            if (s.width < 1 || s.height < 1 || s.fps_num < 1 || s.fps_den < 1 || s.threads < 1)
                return failure(ErrorKind::InvalidArgument, "bad video settings");
            auto e = std::make_unique<FfmpegEncoder>();
            Status st = e->open(path, s, info);
            if (!st.ok) return st;  // e's destructor closes what was opened
            *out = std::move(e);
            return Status{};
        });
    }
};

}  // namespace
}  // namespace tracevol::video_codec

extern "C" __attribute__((visibility("default"))) tracevol::video_codec::Codec*
tracevol_video_codec(int abi) {
    if (abi != tracevol::video_codec::kAbiVersion) return nullptr;
    static tracevol::video_codec::FfmpegCodec codec;
    return &codec;
}
